# Unit tests of the engine's internals (engine/src headers) and of its LAMMPS interchange.
find_package(Threads REQUIRED)
add_executable(engine_unit_tests StepBarrierTest.cpp LammpsIOTest.cpp)
target_link_libraries(engine_unit_tests PRIVATE granular_engine GTest::gtest_main Threads::Threads)
target_include_directories(engine_unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/engine/src)
granular_warnings(engine_unit_tests)
# a broken barrier hangs: fail in a minute, not at the suite's 15
gtest_discover_tests(engine_unit_tests PROPERTIES LABELS unit TIMEOUT 60)
