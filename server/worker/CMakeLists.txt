# granular-worker: the only place where engine, analysis and the job files meet.
add_library(granular_jobio JobFiles.cpp)
target_include_directories(granular_jobio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(granular_jobio PUBLIC granular_schema_json granular_analysis)
granular_warnings(granular_jobio)

add_executable(granular-worker WorkerMain.cpp EngineCommands.cpp)
target_link_libraries(granular-worker PRIVATE granular_jobio granular_engine granular_lammps
                      granular_analysis granular_schema_json)
if(TARGET CLI11::CLI11)
  target_link_libraries(granular-worker PRIVATE CLI11::CLI11)
endif()
target_compile_definitions(granular-worker PRIVATE GRANULAR_VERSION="${PROJECT_VERSION}")
granular_warnings(granular-worker)
# beside granulard, where the daemon looks for it
include(GNUInstallDirs)
install(TARGETS granular-worker RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
