# Physics tests: two bodies against analytic answers, conservation laws, scenes, pours.
function(granular_physics_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE granular_engine GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  granular_warnings(${name})
  gtest_discover_tests(${name} PROPERTIES LABELS physics DISCOVERY_TIMEOUT 60)
endfunction()

granular_physics_test(physics_collision CollisionTest.cpp)
granular_physics_test(physics_conservation ConservationTest.cpp)
granular_physics_test(physics_friction FrictionTest.cpp)
granular_physics_test(physics_scenes ScenesTest.cpp)

add_executable(physics_pour_validation PourValidationTest.cpp)
target_link_libraries(physics_pour_validation PRIVATE granular_engine granular_analysis GTest::gtest_main)
granular_warnings(physics_pour_validation)
# RUN_SERIAL: a pour is the longest test, and the speed it prints is that of free cores
gtest_discover_tests(physics_pour_validation PROPERTIES LABELS validation TIMEOUT 900 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)
granular_physics_test(physics_stability StabilityTest.cpp)
granular_physics_test(physics_model ModelTest.cpp)
