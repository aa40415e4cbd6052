# flashcov::engine — scene, task points, evaluator, gradient, optimizer, outputs.
add_library(flashcov_engine
  atomic_file.cc
  cancel.cc
  limits.cc
  buffer.cc
  mesh_io.cc
  scene.cc
  task_points.cc
  evaluator.cc
  kernels.cc
  visibility_cache.cc
  output.cc
  json.cc
  sha256.cc
  session.cc
  gencity.cc
  bench.cc
  optimizer.cc
  draw.cc
  heatmap.cc
  depth.cc
  plots.cc
  sensor_mesh.cc
)
add_library(flashcov::engine ALIAS flashcov_engine)
target_include_directories(flashcov_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flashcov_engine
  PUBLIC flashcov::sensors flashcov::occlusion TBB::tbb
  PRIVATE assimp::assimp yaml-cpp ${OpenCV_LIBS} flashcov_warnings)
