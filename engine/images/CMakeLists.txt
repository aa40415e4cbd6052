# flashcov::images (engine/README.md, "Rooms").
add_library(flashcov_images
  depth.cc
  draw.cc
  heatmap.cc
  plots.cc
  png.cc
  viewer.cc
)
add_library(flashcov::images ALIAS flashcov_images)
target_include_directories(flashcov_images PUBLIC ${PROJECT_SOURCE_DIR})
find_package(ZLIB REQUIRED)
target_link_libraries(flashcov_images PUBLIC flashcov::output PRIVATE ${OpenCV_LIBS} ZLIB::ZLIB
                      flashcov_warnings)
# The viewer's page (engine/images/viewer.h, FindViewerPage): built into the build tree's
# share/flashcov/viewer by apps/viewer (when node is found), installed under share/.
target_compile_definitions(flashcov_images PRIVATE
  FLASHCOV_BUILD_VIEWER_DIR="${PROJECT_BINARY_DIR}/share/flashcov/viewer"
  FLASHCOV_INSTALL_VIEWER_DIR="${CMAKE_INSTALL_FULL_DATADIR}/flashcov/viewer")
