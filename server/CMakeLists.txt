# server/: granulard (http/, jobs/, executors/, granulard/) and granular-worker (worker/).
# granular_server: everything but main, so that the router and handlers are tested without
# sockets. Beast appears only in http/HttpServer.cpp.
add_library(granular_server STATIC
  http/HttpTypes.cpp
  http/Router.cpp
  http/Metrics.cpp
  http/Api.cpp
  http/HttpServer.cpp
  jobs/Sha256.cpp
  jobs/StudyPlanner.cpp
  jobs/SeedAggregate.cpp
  jobs/ResultIngestor.cpp
  jobs/JobManager.cpp
  jobs/Log.cpp
  executors/LocalExecutor.cpp
  executors/Command.cpp
  executors/SlurmExecutor.cpp)
target_include_directories(granular_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(granular_server PUBLIC granular_store granular_schema_json granular_analysis
                      Boost::json Boost::url)
find_package(Threads REQUIRED)
target_link_libraries(granular_server PUBLIC Threads::Threads)
# job and study identities: SHA-256 of libcrypto (jobs/Sha256.cpp)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(granular_server PRIVATE OpenSSL::Crypto)
if(TARGET granular_engine)
  # dt stability and scene checks at submission (400 instead of a failed job)
  target_link_libraries(granular_server PUBLIC granular_engine granular_lammps)
  # speed-accuracy studies: restitution probes and the stability map run the engine
  target_sources(granular_server PRIVATE jobs/SpeedAccuracy.cpp)
  target_compile_definitions(granular_server PRIVATE GRANULAR_HAVE_ENGINE=1)
endif()
granular_warnings(granular_server)

add_executable(granulard granulard/main.cpp granulard/DaemonConfig.cpp)
target_link_libraries(granulard PRIVATE granular_server)
if(TARGET CLI11::CLI11)
  target_link_libraries(granulard PRIVATE CLI11::CLI11)
endif()
target_compile_definitions(granulard PRIVATE
  GRANULAR_VERSION="${PROJECT_VERSION}"
  $<$<NOT:$<TARGET_EXISTS:granular_engine>>:GRANULAR_ENGINE_VERSION="${GRANULAR_ENGINE_VERSION}">)
granular_warnings(granulard)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/worker/CMakeLists.txt)
  add_subdirectory(worker)
endif()
