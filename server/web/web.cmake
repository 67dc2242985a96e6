# The dashboard (included from server/CMakeLists.txt, so that nothing but the assets lands in
# <build>/server/web): our modules in src/ and three.js from npm (pinned in package-lock.json; run
# `npm ci --prefix server/web` once) are copied flat into <build>/server/web, next to granulard,
# which serves them at / and /web/{name} (its --web-root default). No bundler: the browser loads
# the ES modules as they are.
set(GRANULAR_WEB_DIR ${CMAKE_CURRENT_BINARY_DIR}/web CACHE INTERNAL "the dashboard's built files")
file(GLOB GRANULAR_WEB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/src/*)
set(three ${CMAKE_CURRENT_SOURCE_DIR}/web/node_modules/three/build/three.module.min.js)
set(outputs)
foreach(source IN LISTS GRANULAR_WEB_SOURCES)
  get_filename_component(name ${source} NAME)
  add_custom_command(OUTPUT ${GRANULAR_WEB_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${GRANULAR_WEB_DIR}/${name}
    DEPENDS ${source} VERBATIM)
  list(APPEND outputs ${GRANULAR_WEB_DIR}/${name})
endforeach()
if(EXISTS ${three})
  add_custom_command(OUTPUT ${GRANULAR_WEB_DIR}/three.module.min.js
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${three} ${GRANULAR_WEB_DIR}/three.module.min.js
    DEPENDS ${three} VERBATIM)
  list(APPEND outputs ${GRANULAR_WEB_DIR}/three.module.min.js)
  set(GRANULAR_WEB_HAVE_THREE ON CACHE INTERNAL "three.js is installed for the dashboard")
else()
  message(WARNING "dashboard: ${three} is missing (run `npm ci --prefix server/web`); "
                  "the 3-D view and the browser test need it")
  set(GRANULAR_WEB_HAVE_THREE OFF CACHE INTERNAL "three.js is installed for the dashboard")
endif()
add_custom_target(granular_web ALL DEPENDS ${outputs})
install(FILES ${outputs} DESTINATION share/granular/web)
