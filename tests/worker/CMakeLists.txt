# The worker binary end to end.
add_test(NAME worker_end_to_end
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/worker_test.py $<TARGET_FILE:granular-worker>)
set_tests_properties(worker_end_to_end PROPERTIES LABELS integration TIMEOUT 600)
