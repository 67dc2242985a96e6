# engine/: the DEM engine. Links Eigen and schema's value types only: no JSON, HTTP, SQLite.
add_library(granular_engine
  src/Simulation.cpp
  src/Forces.cpp
  src/Neighbours.cpp
  src/Pour.cpp
  src/Checkpoint.cpp
  src/SceneSpec.cpp
  src/LammpsIO.cpp
  src/Probe.cpp)
target_include_directories(granular_engine PUBLIC include PRIVATE src)
target_link_libraries(granular_engine PUBLIC granular_schema PRIVATE OpenMP::OpenMP_CXX Eigen3::Eigen)
target_compile_options(granular_engine PRIVATE $<$<CONFIG:Release>:-O3 -march=${GRANULAR_MARCH}> -fno-math-errno -fno-trapping-math)
target_compile_definitions(granular_engine PUBLIC GRANULAR_ENGINE_VERSION="${GRANULAR_ENGINE_VERSION}")
granular_warnings(granular_engine)
