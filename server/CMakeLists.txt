# server/: granulard (http/, jobs/, executors/, granulard/) and granular-worker (worker/).
# granular_server: everything but main, so that the router and handlers are tested without
# sockets. Beast appears only in http/HttpServer.cpp.
add_library(granular_server STATIC
  http/HttpTypes.cpp
  http/Router.cpp
  common/Metrics.cpp
  http/Api.cpp
  http/StudyCache.cpp
  http/Access.cpp
  common/TokenFile.cpp
  http/Report.cpp
  http/StaticFiles.cpp
  http/HttpServer.cpp
  jobs/Sha256.cpp
  jobs/EngineChecks.cpp
  jobs/StudyPlanner.cpp
  jobs/SpeedAccuracy.cpp
  jobs/ResultIngestor.cpp
  jobs/JobManager.cpp
  common/Log.cpp
  common/DiskSpace.cpp
  executors/LocalExecutor.cpp
  executors/Command.cpp
  executors/SlurmExecutor.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/http/OpenApiDocument.cpp)
# the API's OpenAPI document, embedded as bytes; rebuilt whenever openapi.json changes
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/http/OpenApiDocument.cpp
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/http/openapi.json
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/http/OpenApiDocument.cpp
          -DNAMESPACE=granular::server -DFUNCTION=openApiDocument
          -DHEADER=http/OpenApiDocument.hpp -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/http/openapi.json ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  COMMENT "Embedding server/http/openapi.json" VERBATIM)
target_include_directories(granular_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(granular_server PUBLIC granular_store granular_schema_json granular_analysis
                      Boost::json Boost::url)
find_package(Threads REQUIRED)
target_link_libraries(granular_server PUBLIC Threads::Threads)
# granulard does not link the engine: the engine's checks at submission run as
# `granular-worker check` and a speed-accuracy study's probes as a probe job (`granular-worker
# probe`), both child processes.
# job and study identities: SHA-256 of libcrypto (jobs/Sha256.cpp)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(granular_server PRIVATE OpenSSL::Crypto)
granular_warnings(granular_server)

add_executable(granulard granulard/main.cpp granulard/DaemonConfig.cpp)
target_link_libraries(granulard PRIVATE granular_server)
if(TARGET CLI11::CLI11)
  target_link_libraries(granulard PRIVATE CLI11::CLI11)
endif()
target_compile_definitions(granulard PRIVATE
  GRANULAR_VERSION="${PROJECT_VERSION}"
  GRANULAR_ENGINE_VERSION="${GRANULAR_ENGINE_VERSION}")
granular_warnings(granulard)
# the dashboard's files, copied next to granulard (its default --web-root)
include(web/web.cmake)
add_dependencies(granulard granular_web)
include(GNUInstallDirs)
install(TARGETS granulard RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/worker/CMakeLists.txt)
  add_subdirectory(worker)
  # the analysis block of a study is checked at submission with the worker's own parser
  target_link_libraries(granular_server PUBLIC granular_jobio)
endif()
