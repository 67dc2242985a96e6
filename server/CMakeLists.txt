# server/: granulard (http/, jobs/, executors/) and granular-worker (worker/).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/worker/CMakeLists.txt)
  add_subdirectory(worker)
endif()
