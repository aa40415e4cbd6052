# flashcov::optimize (engine/README.md, "Rooms").
add_library(flashcov_optimize
  optimizer.cc
)
add_library(flashcov::optimize ALIAS flashcov_optimize)
target_include_directories(flashcov_optimize PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flashcov_optimize PUBLIC flashcov::coverage PRIVATE  flashcov_warnings)
