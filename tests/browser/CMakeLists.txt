# The web dashboard in headless Chromium (Selenium, Debian's python3-selenium, chromium and
# chromium-driver) against the real granulard; skipped (exit 77) where those are missing.
# System Python: python3-selenium is a Debian package.
find_program(GRANULAR_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT GRANULAR_SYSTEM_PYTHON)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  set(GRANULAR_SYSTEM_PYTHON ${Python3_EXECUTABLE})
endif()
add_test(NAME browser.dashboard
  COMMAND ${GRANULAR_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_test.py
          --granulard $<TARGET_FILE:granulard> --worker $<TARGET_FILE:granular-worker>
          --screenshots ${CMAKE_CURRENT_BINARY_DIR}/screenshots)
set_tests_properties(browser.dashboard PROPERTIES LABELS integration TIMEOUT 600
                     SKIP_RETURN_CODE 77)
