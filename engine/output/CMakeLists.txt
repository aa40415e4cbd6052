# flashcov::output (engine/README.md, "Rooms").
add_library(flashcov_output
  output.cc
  sensor_mesh.cc
)
add_library(flashcov::output ALIAS flashcov_output)
target_include_directories(flashcov_output PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flashcov_output PUBLIC flashcov::coverage PRIVATE  flashcov_warnings)
