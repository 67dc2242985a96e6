# schema/: the contract. Three targets so that each user links only what it needs:
#   granular_schema       value types (Packing, JobSpec, JobResult, Statistics), their validation and LAMMPS text
#                         formats; no I/O but AtomicFile (the one way any module writes a file)
#   granular_schema_json  their JSON mapping (Boost.JSON), the canonical JSON writer and the
#                         particle and contact tables (CSV/JSON rows, CSV reader)
#   granular_store        the SQLite store and migrations (see schema/sql/)
add_library(granular_schema
  src/AtomicFile.cpp
  src/Packing.cpp
  src/LammpsFormat.cpp
  src/JobSpec.cpp)
target_include_directories(granular_schema PUBLIC include)
granular_warnings(granular_schema)

add_library(granular_schema_json
  src/CanonicalJson.cpp
  src/JobSpecJson.cpp
  src/JobResultJson.cpp
  src/PackingTables.cpp
  src/SpeedAccuracyJson.cpp)
target_include_directories(granular_schema_json PUBLIC include)
target_link_libraries(granular_schema_json PUBLIC granular_schema Boost::json)
granular_warnings(granular_schema_json)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/store.cmake)
  include(store.cmake)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/statistics.cmake)
  include(statistics.cmake)
endif()
