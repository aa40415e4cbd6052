# flashcov::base (engine/README.md, "Rooms").
add_library(flashcov_base
  atomic_file.cc
  buffer.cc
  cancel.cc
  json.cc
  limits.cc
  sha256.cc
)
add_library(flashcov::base ALIAS flashcov_base)
target_include_directories(flashcov_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flashcov_base PUBLIC flashcov::sensors TBB::tbb PRIVATE  flashcov_warnings)
