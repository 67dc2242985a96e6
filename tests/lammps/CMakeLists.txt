# Physics equivalence with LAMMPS (skipped when lmp is not installed).
add_executable(lammps_equivalence LammpsEquivalenceTest.cpp)
target_link_libraries(lammps_equivalence PRIVATE granular_engine GTest::gtest_main)
granular_warnings(lammps_equivalence)
gtest_discover_tests(lammps_equivalence PROPERTIES LABELS physics TIMEOUT 300 DISCOVERY_TIMEOUT 60)
