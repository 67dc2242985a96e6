# The JSON mapping of the statistics types (Statistics.hpp) into granular_schema_json.
target_sources(granular_schema_json PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/StatisticsJson.cpp)
