# client/: granctl, the command-line client. It speaks only HTTP (DESIGN §4): Boost.Beast for
# the connection, Boost.URL for --server, Boost.JSON for bodies, CLI11 for the command line.
# It never links the store (no SQLite here).
find_package(Threads REQUIRED)

add_executable(granctl
  src/main.cpp
  src/Commands.cpp
  src/HttpClient.cpp
  src/ProgressView.cpp
  src/ServerAddress.cpp
  src/Shell.cpp
  src/TextTable.cpp)
target_include_directories(granctl PRIVATE include)
target_link_libraries(granctl PRIVATE Boost::headers Boost::json Boost::url Threads::Threads)
if(TARGET CLI11::CLI11)
  target_link_libraries(granctl PRIVATE CLI11::CLI11)
elseif(NOT EXISTS /usr/include/CLI/CLI.hpp)
  message(FATAL_ERROR "granctl needs CLI11 (Debian: libcli11-dev; deploy/install-deps.sh)")
endif()
target_compile_definitions(granctl PRIVATE GRANULAR_VERSION="${PROJECT_VERSION}")
granular_warnings(granctl)
