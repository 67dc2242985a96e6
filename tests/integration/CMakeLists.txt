# Integration tests: the real granulard and granular-worker, driven over HTTP on a free
# loopback port with a temporary data dir (tests/integration/granular_it.py, stdlib Python and
# python3-jsonschema: every response is checked against server/http/openapi.json).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(GRANULAR_IT_TESTS lifecycle graceful kill_restart crash_cancel bad_requests load query auth
    access)
foreach(test IN LISTS GRANULAR_IT_TESTS)
  add_test(NAME integration.${test}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/granular_it.py ${test}
            --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>)
  set_tests_properties(integration.${test} PROPERTIES LABELS integration TIMEOUT 900)
endforeach()

# Every error code of the OpenAPI document, provoked over HTTP (openapi_it.py)
add_test(NAME integration.openapi
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/openapi_it.py errors
          --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>)
set_tests_properties(integration.openapi PROPERTIES LABELS integration TIMEOUT 300)

# The Slurm executor on a real single-node Slurm cluster that the test brings up and stops
# itself (munged, slurmctld, slurmd under a temporary directory); skipped (exit 77) only where
# the slurm-wlm and munge programs are not installed.
add_test(NAME integration.slurm
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/slurm_it.py
          --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>)
set_tests_properties(integration.slurm PROPERTIES LABELS integration TIMEOUT 300
                     SKIP_RETURN_CODE 77)

# a tiny speed-accuracy study through the daemon and granctl
add_test(NAME integration.speed_accuracy
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/granular_it.py speed_accuracy
          --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>
          --granctl $<TARGET_FILE:granctl>)
set_tests_properties(integration.speed_accuracy PROPERTIES LABELS integration TIMEOUT 600)

# Defences against untrusted clients: the query pool, its guards and watchdog, and the
# case-insensitive Bearer scheme, the example config and the root warning (trust_it.py).
foreach(test IN ITEMS query_guards bearer_case daemon_setup)
  add_test(NAME integration.trust_${test}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/trust_it.py ${test}
            --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>)
  set_tests_properties(integration.trust_${test} PROPERTIES LABELS integration TIMEOUT 300)
endforeach()

# deploy/granulard.service passes systemd-analyze verify and keeps its hardening; skipped
# (exit 77) where systemd-analyze is not installed.
add_test(NAME integration.systemd_unit
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_unit_it.sh
          ${PROJECT_SOURCE_DIR}/deploy/granulard.service
          $<TARGET_FILE:granulard> $<TARGET_FILE:granular-worker>)
set_tests_properties(integration.systemd_unit PROPERTIES LABELS integration TIMEOUT 60
                     SKIP_RETURN_CODE 77)

# A random-kill soak: 8 SIGKILLs of the daemon and of workers over a small study; every job
# succeeds once and serves the tables of an undisturbed run, byte for byte (soak_it.py).
add_test(NAME integration.soak
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/soak_it.py soak
          --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>)
set_tests_properties(integration.soak PROPERTIES LABELS integration TIMEOUT 600)

# Durability (durable_it.py): a worker killed while the store refuses writes is requeued by the
# reaper without a restart; the data directory on a full 8 MiB tmpfs (skipped, exit 77, where
# mounting is not possible): 507 disk_full, reads served, jobs failed disk_full, then rerun.
foreach(test IN ITEMS killed_worker disk_full)
  add_test(NAME integration.durable_${test}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/durable_it.py ${test}
            --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>)
  set_tests_properties(integration.durable_${test} PROPERTIES LABELS integration TIMEOUT 180
                       SKIP_RETURN_CODE 77)
endforeach()

# The reproduction report of the paper: a scaled-down copy of the quick study of
# client/examples/silbert2002-quick.json through the daemon and granctl (report_it.py).
add_test(NAME integration.granular_report
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/report_it.py silbert2002
          --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>
          --granctl $<TARGET_FILE:granctl>)
set_tests_properties(integration.granular_report PROPERTIES LABELS integration TIMEOUT 600)
