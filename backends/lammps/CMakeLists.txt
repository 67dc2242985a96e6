# backends/lammps/: the LAMMPS backend: a job written as a LAMMPS deck with the same
# physics, run with MPI as a child process, its final state read back into a schema::Packing.
# Links the engine for the pour (both engines start from the identical column), LammpsIO and the
# scene checks; no JSON, HTTP or SQLite. LAMMPS is GPL: we drive its executable, we link no code.
add_library(granular_lammps
  src/LammpsModel.cpp
  src/LammpsDeck.cpp
  src/LammpsProcess.cpp
  src/LammpsResult.cpp
  src/LammpsBackend.cpp)
target_include_directories(granular_lammps PUBLIC include PRIVATE src)
target_link_libraries(granular_lammps PUBLIC granular_engine granular_schema)
granular_warnings(granular_lammps)
