# The golden packings: the worker's outputs byte for byte against tests/regression/golden.
# Regenerate deliberately with: python3 tests/regression/regression.py WORKER --update
add_test(NAME regression.golden
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/regression.py $<TARGET_FILE:granular-worker>)
set_tests_properties(regression.golden PROPERTIES LABELS regression TIMEOUT 900)
