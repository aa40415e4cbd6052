# flashcov::images (engine/README.md, "Rooms").
add_library(flashcov_images
  depth.cc
  draw.cc
  heatmap.cc
  plots.cc
  png.cc
)
add_library(flashcov::images ALIAS flashcov_images)
target_include_directories(flashcov_images PUBLIC ${PROJECT_SOURCE_DIR})
find_package(ZLIB REQUIRED)
target_link_libraries(flashcov_images PUBLIC flashcov::output PRIVATE ${OpenCV_LIBS} ZLIB::ZLIB
                      flashcov_warnings)
