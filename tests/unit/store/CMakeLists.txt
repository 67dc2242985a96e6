# Store unit tests: migrations from every earlier version, queue fairness, ingest, read-only SQL.
add_executable(granular_store_tests StoreTest.cpp QueryPoolTest.cpp)
target_link_libraries(granular_store_tests PRIVATE granular_store GTest::gtest_main)
granular_warnings(granular_store_tests)
gtest_discover_tests(granular_store_tests PROPERTIES LABELS unit)

# Router, planner, aggregation, handlers and access checks of granulard, without sockets.
add_executable(granular_server_unit_tests ServerUnitTest.cpp OpenApiTest.cpp AccessTest.cpp)
target_link_libraries(granular_server_unit_tests PRIVATE granular_server GTest::gtest_main)
# the planner asks the real worker for the engine's checks
target_compile_definitions(granular_server_unit_tests PRIVATE
  GRANULAR_TEST_WORKER="$<TARGET_FILE:granular-worker>")
add_dependencies(granular_server_unit_tests granular-worker)
# the golden packings of tests/regression are read back by the result and table tests
target_compile_definitions(granular_server_unit_tests PRIVATE
                           GRANULAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
granular_warnings(granular_server_unit_tests)
gtest_discover_tests(granular_server_unit_tests PROPERTIES LABELS unit)

# The 128 000-particle / 400 000-contact ingest (prints time and bytes per contact; label bench).
add_executable(granular_store_ingest_bench IngestBench.cpp)
target_link_libraries(granular_store_ingest_bench PRIVATE granular_server)
granular_warnings(granular_store_ingest_bench)
add_test(NAME bench.store_ingest COMMAND granular_store_ingest_bench)
set_tests_properties(bench.store_ingest PROPERTIES LABELS bench TIMEOUT 300)

# The dashboard's static files and the worker-log route, without sockets.
add_executable(granular_static_files_tests StaticFilesTest.cpp)
target_link_libraries(granular_static_files_tests PRIVATE granular_server GTest::gtest_main)
target_compile_definitions(granular_static_files_tests PRIVATE
  GRANULAR_TEST_WORKER="$<TARGET_FILE:granular-worker>")
add_dependencies(granular_static_files_tests granular-worker)
granular_warnings(granular_static_files_tests)
gtest_discover_tests(granular_static_files_tests PROPERTIES LABELS unit)

# The job manager against refused store writes, dead workers, stale results, a full disk and the
# free-space reserve (a shell-script worker, the real store and executor); the disk helpers.
add_executable(granular_jobmanager_tests JobManagerTest.cpp)
target_link_libraries(granular_jobmanager_tests PRIVATE granular_server SQLite::SQLite3
                      GTest::gtest_main)
target_compile_definitions(granular_jobmanager_tests PRIVATE
                           GRANULAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
granular_warnings(granular_jobmanager_tests)
gtest_discover_tests(granular_jobmanager_tests PROPERTIES LABELS unit)

# Studies of several series: planning and the memberships the report reads back.
add_executable(granular_series_tests SeriesPlannerTest.cpp)
target_link_libraries(granular_series_tests PRIVATE granular_server GTest::gtest_main)
target_compile_definitions(granular_series_tests PRIVATE
  GRANULAR_TEST_WORKER="$<TARGET_FILE:granular-worker>")
add_dependencies(granular_series_tests granular-worker)
granular_warnings(granular_series_tests)
gtest_discover_tests(granular_series_tests PROPERTIES LABELS unit)
