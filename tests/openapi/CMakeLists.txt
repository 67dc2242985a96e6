# The OpenAPI document (server/http/openapi.json) against docs/http-api.md, and linted with the
# npm tools pinned here (npm ci --prefix tests/openapi; .ci/run installs them). The router and
# the responses are checked by unit.OpenApi (tests/unit/store/OpenApiTest.cpp) and the
# integration tests (tests/integration/openapi_check.py, integration.openapi).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME openapi.docs
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py
          --doc ${PROJECT_SOURCE_DIR}/docs/http-api.md
          --openapi ${PROJECT_SOURCE_DIR}/server/http/openapi.json)
set_tests_properties(openapi.docs PROPERTIES LABELS unit TIMEOUT 60)

# redocly lint, openapi-typescript and tsc over the generated types; skipped (exit 77) only
# where tests/openapi/node_modules is not installed
add_test(NAME openapi.lint
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint.sh ${PROJECT_SOURCE_DIR}/server/http/openapi.json)
set_tests_properties(openapi.lint PROPERTIES LABELS unit TIMEOUT 300 SKIP_RETURN_CODE 77)
