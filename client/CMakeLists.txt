# client/: granctl, the command-line client. It speaks only HTTP: Boost.Beast for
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

# The manual page and the shell completions, written by granctl itself from its command line.
include(GNUInstallDirs)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/granctl.1 ${CMAKE_CURRENT_BINARY_DIR}/granctl.bash
         ${CMAKE_CURRENT_BINARY_DIR}/_granctl
  COMMAND granctl man > ${CMAKE_CURRENT_BINARY_DIR}/granctl.1
  COMMAND granctl completion bash > ${CMAKE_CURRENT_BINARY_DIR}/granctl.bash
  COMMAND granctl completion zsh > ${CMAKE_CURRENT_BINARY_DIR}/_granctl
  DEPENDS granctl
  COMMENT "granctl: manual page and shell completions")
add_custom_target(granctl_docs ALL
  DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/granctl.1 ${CMAKE_CURRENT_BINARY_DIR}/granctl.bash
          ${CMAKE_CURRENT_BINARY_DIR}/_granctl)
install(TARGETS granctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/granctl.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/granctl.bash
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME granctl)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_granctl
        DESTINATION ${CMAKE_INSTALL_DATADIR}/zsh/site-functions)
