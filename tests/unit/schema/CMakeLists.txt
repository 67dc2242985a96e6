# schema's own utilities: the atomic file writer every module uses.
add_executable(granular_schema_tests AtomicFileTest.cpp)
target_link_libraries(granular_schema_tests PRIVATE granular_schema GTest::gtest_main)
granular_warnings(granular_schema_tests)
gtest_discover_tests(granular_schema_tests PROPERTIES LABELS unit)
