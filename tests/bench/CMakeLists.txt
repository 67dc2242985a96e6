# Benchmarks: never timed assertions in tests. granular-scene-bench makes the benchmark scene
# and times granular on it; side_by_side.py runs it against LAMMPS on the identical state.
function(granular_engine_tool name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE granular_engine)
  if(TARGET CLI11::CLI11)
    target_link_libraries(${name} PRIVATE CLI11::CLI11)
  endif()
  granular_warnings(${name})
endfunction()
granular_engine_tool(granular-scene-bench SceneBench.cpp)

find_package(benchmark REQUIRED)
add_executable(engine_bench EngineBench.cpp)
target_link_libraries(engine_bench PRIVATE granular_engine benchmark::benchmark)
granular_warnings(engine_bench)

# granular-settle-trace: how a pour comes to rest, interval by interval (to choose the settle
# criteria from measurements)
granular_engine_tool(granular-settle-trace SettleTrace.cpp)
