# tests/python/: the Python package granular-client (client/python), installed into a fresh
# virtual environment by the test itself, against the real granulard. Label: integration.
# Needs python3-venv, python3-pip and python3-setuptools (deploy/install-deps.sh).
if(NOT TARGET granulard OR NOT TARGET granular-worker)
  message(STATUS "tests/python: granulard or granular-worker missing; skipped")
  return()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME python.granular
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_granular.py -v)
set_tests_properties(python.granular PROPERTIES
  LABELS integration
  TIMEOUT 900
  ENVIRONMENT "GRANULARD=$<TARGET_FILE:granulard>;GRANULAR_WORKER=$<TARGET_FILE:granular-worker>;GRANULAR_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
