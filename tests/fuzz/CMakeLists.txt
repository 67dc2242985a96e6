# libFuzzer targets. In a build configured with clang++ and -DGRANULAR_FUZZ=ON (what run.sh does
# in its own build directory) they are built here, with every library instrumented for coverage
# and checked by ASan and UBSan (the flags are set in the top-level CMakeLists.txt). In the
# normal build, the CTest test fuzz.smoke runs `run.sh --if-built 100000` on the source tree's
# build-fuzz directory: it updates that build and runs each target for 1e5 inputs, and it is
# skipped (exit 77) until `tests/fuzz/run.sh --build-only` (a step of the README's set-up) has
# created the build, or where clang++ or libFuzzer's runtime is missing.
if(GRANULAR_FUZZ)
  # clang 14 fails on the coroutines of HttpServer.cpp under the sanitizers ("Cannot represent
  # a difference across sections"); the fuzz targets do not reach that file anyway
  set_source_files_properties(${PROJECT_SOURCE_DIR}/server/http/HttpServer.cpp
                              DIRECTORY ${PROJECT_SOURCE_DIR}/server
                              PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all")
  foreach(name IN ITEMS study_spec http_request)
    if(name STREQUAL "study_spec")
      set(source StudySpecFuzz.cpp)
    else()
      set(source HttpRequestFuzz.cpp)
    endif()
    add_executable(fuzz_${name} ${source})
    target_link_libraries(fuzz_${name} PRIVATE granular_server)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    granular_warnings(fuzz_${name})
  endforeach()
else()
  add_test(NAME fuzz.smoke
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --if-built 100000 ${PROJECT_SOURCE_DIR}/build-fuzz)
  set_tests_properties(fuzz.smoke PROPERTIES LABELS fuzz TIMEOUT 900 SKIP_RETURN_CODE 77)
endif()
