# Benchmarks: never timed assertions in tests. granular-scene-bench makes the benchmark scene
# and times granular on it; side_by_side.py runs it against LAMMPS on the identical state.
add_executable(granular-scene-bench SceneBench.cpp)
target_link_libraries(granular-scene-bench PRIVATE granular_engine)
if(TARGET CLI11::CLI11)
  target_link_libraries(granular-scene-bench PRIVATE CLI11::CLI11)
endif()
granular_warnings(granular-scene-bench)

find_package(benchmark REQUIRED)
add_executable(engine_bench EngineBench.cpp)
target_link_libraries(engine_bench PRIVATE granular_engine benchmark::benchmark)
granular_warnings(engine_bench)

# granular-settle-trace: how a pour comes to rest, interval by interval (to choose the settle
# criteria from measurements)
add_executable(granular-settle-trace SettleTrace.cpp)
target_link_libraries(granular-settle-trace PRIVATE granular_engine)
if(TARGET CLI11::CLI11)
  target_link_libraries(granular-settle-trace PRIVATE CLI11::CLI11)
endif()
granular_warnings(granular-settle-trace)
