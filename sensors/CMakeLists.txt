# flashcov::sensors — the flash LiDAR model (sensors/README.md). Eigen only.
add_library(flashcov_sensors
  model.cc
)
add_library(flashcov::sensors ALIAS flashcov_sensors)
target_include_directories(flashcov_sensors PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flashcov_sensors PUBLIC Eigen3::Eigen PRIVATE flashcov_warnings)
