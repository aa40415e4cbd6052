# The flashcov command line.
add_executable(flashcov
  main.cc
  cli.cc
  job_progress.cc
  run_info.cc
  evaluate_job.cc
  cmd_scene.cc
  cmd_sensors.cc
  cmd_evaluate.cc
  cmd_gencity.cc
  cmd_bench.cc
  cmd_optimize.cc
  cmd_depth.cc
  mpi.cc
)
target_compile_definitions(flashcov PRIVATE FLASHCOV_VERSION="${PROJECT_VERSION}")
target_link_libraries(flashcov PRIVATE flashcov::engine flashcov_warnings)
if(MPI_C_FOUND)
  # The C API alone (no C++ bindings, which need their own library).
  target_compile_definitions(flashcov PRIVATE FLASHCOV_HAVE_MPI OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)
  target_link_libraries(flashcov PRIVATE MPI::MPI_C)
endif()
install(TARGETS flashcov RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The page of the output `viewer`, bundled when node is found (apps/viewer/README.md).
add_subdirectory(viewer)

# The C++ API (libflashcov) and the Python module over it, front ends like the command line.
if(FLASHCOV_LIBRARY)
  add_subdirectory(library)
  add_subdirectory(python)
endif()
