# Unit tests of analysis/ on synthetic packings with known answers (every *Test.cpp here, so
# that a statistic's test is its own file), and analysis_bench: the 128 000-particle timing (a
# program, not a test; label bench if run by CTest).
file(GLOB GRANULAR_ANALYSIS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cpp)
add_executable(analysis_unit_tests ${GRANULAR_ANALYSIS_TESTS})
target_link_libraries(analysis_unit_tests PRIVATE granular_analysis granular_schema_json
                      GTest::gtest_main)
granular_warnings(analysis_unit_tests)
gtest_discover_tests(analysis_unit_tests PROPERTIES LABELS unit)

add_executable(analysis_bench AnalysisBench.cpp)
target_link_libraries(analysis_bench PRIVATE granular_analysis granular_schema_json OpenMP::OpenMP_CXX)
granular_warnings(analysis_bench)
