cmake_minimum_required(VERSION 3.20)
project(granular VERSION 0.3.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(cmake/GranularWarnings.cmake)

# The engine's instruction set, the best the build machine runs: x86-64-v4 (AVX-512: 8-wide
# contact law, 32 vector registers), x86-64-v3 (AVX2 + FMA), else x86-64-v2. The binaries then
# run on machines with the same or a newer level. Override with -DGRANULAR_MARCH=... (e.g.
# x86-64-v2 for a portable build, native for this CPU).
if(NOT DEFINED GRANULAR_MARCH)
  include(CheckCXXSourceRuns)
  check_cxx_source_runs("int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"avx512f\") && __builtin_cpu_supports(\"avx512vl\") && __builtin_cpu_supports(\"avx512bw\") && __builtin_cpu_supports(\"avx512dq\") && __builtin_cpu_supports(\"avx512cd\") && __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1; }"
                        GRANULAR_HOST_HAS_AVX512)
  check_cxx_source_runs("int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1; }"
                        GRANULAR_HOST_HAS_AVX2_FMA)
  if(GRANULAR_HOST_HAS_AVX512)
    set(GRANULAR_MARCH "x86-64-v4" CACHE STRING "-march of the engine")
  elseif(GRANULAR_HOST_HAS_AVX2_FMA)
    set(GRANULAR_MARCH "x86-64-v3" CACHE STRING "-march of the engine")
  else()
    set(GRANULAR_MARCH "x86-64-v2" CACHE STRING "-march of the engine")
  endif()
endif()
message(STATUS "granular engine: -march=${GRANULAR_MARCH}")

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.81 REQUIRED COMPONENTS json url)
find_package(SQLite3 REQUIRED)
find_package(CLI11 CONFIG QUIET)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot-c++)

# The engine version is part of every job's identity (its hash includes it): bump it when results change.
set(GRANULAR_ENGINE_VERSION "${PROJECT_VERSION}")

# libFuzzer targets (tests/fuzz): every library instrumented for coverage, ASan and UBSan.
# Used by tests/fuzz/run.sh in a build directory of its own; needs clang++.
option(GRANULAR_FUZZ "build the libFuzzer targets of tests/fuzz (clang++ only)" OFF)
if(GRANULAR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "GRANULAR_FUZZ=ON needs clang++ (CMAKE_CXX_COMPILER=clang++), not "
                        "${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()

enable_testing()

add_subdirectory(schema)
add_subdirectory(engine)
add_subdirectory(backends/lammps)
add_subdirectory(analysis)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tests)
