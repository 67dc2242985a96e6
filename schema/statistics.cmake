# The JSON mapping of the statistics types (Statistics.hpp) into granular_schema_json: the whole
# blocks and the first set of statistics in src/StatisticsJson.cpp, each statistic added since in
# its own src/statistics/*Json.cpp (picked up here; its one line is in StatisticList.hpp).
file(GLOB GRANULAR_STATISTIC_JSON_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/src/statistics/*.cpp)
target_sources(granular_schema_json PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/StatisticsJson.cpp
                                            ${GRANULAR_STATISTIC_JSON_SOURCES})
