# tests/client/: the real granctl against the real granulard (and its real worker) on a loopback
# port with a temporary data dir. Label: integration. Needs /usr/bin/python3 (standard library).
if(NOT TARGET granctl OR NOT TARGET granulard OR NOT TARGET granular-worker)
  message(STATUS "tests/client: granctl, granulard or granular-worker missing; skipped")
  return()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# One CTest entry per TestCase class; each starts its own daemon.
foreach(case Results ExitCodes Progress Polish Daemons Restart)
  add_test(NAME client.granctl.${case}
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/test_granctl.py -v ${case})
  set_tests_properties(client.granctl.${case} PROPERTIES
    LABELS integration
    TIMEOUT 600
    ENVIRONMENT "GRANCTL=$<TARGET_FILE:granctl>;GRANULARD=$<TARGET_FILE:granulard>;GRANULAR_WORKER=$<TARGET_FILE:granular-worker>;GRANULAR_SOURCE_DIR=${PROJECT_SOURCE_DIR};GRANULAR_BUILD_DIR=${PROJECT_BINARY_DIR}")
endforeach()
