# The worker binary end to end (issue [1]: granular-worker; points 6 and 8).
add_test(NAME worker_end_to_end
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/worker_test.py $<TARGET_FILE:granular-worker>)
set_tests_properties(worker_end_to_end PROPERTIES LABELS integration TIMEOUT 600)
