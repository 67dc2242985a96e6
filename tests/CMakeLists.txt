find_package(GTest REQUIRED)
include(GoogleTest)

# Each folder adds its own executables; labels: unit, physics, integration, regression, validation.
foreach(sub unit/analysis unit/schema unit/store unit/engine physics lammps worker client python integration openapi browser regression bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
