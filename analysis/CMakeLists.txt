# analysis/: statistics of a Packing and their pictures. Depends on schema's value types, Eigen
# (Levenberg–Marquardt), PLplot (svg pictures) and OpenMP; no I/O libraries. Each statistic's
# class is in src/statistics/ (picked up here; its one registry line is in
# schema/StatisticList.hpp).
file(GLOB GRANULAR_STATISTIC_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/src/statistics/*.cpp)
add_library(granular_analysis
  ${GRANULAR_STATISTIC_SOURCES}
  src/StatisticRegistry.cpp
  src/AnalysisConfig.cpp
  src/Analysis.cpp
  src/ForceLaw.cpp
  src/PairStatistics.cpp
  src/Networks.cpp
  src/Aggregate.cpp
  src/Warnings.cpp
  src/Plots.cpp
  src/PaperFigures.cpp
  src/PaperClaims.cpp)
target_include_directories(granular_analysis PUBLIC include)
target_link_libraries(granular_analysis
  PUBLIC granular_schema
  PRIVATE Eigen3::Eigen PkgConfig::PLPLOT OpenMP::OpenMP_CXX)
granular_warnings(granular_analysis)
