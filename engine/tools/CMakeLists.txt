# flashcov::tools (engine/README.md, "Rooms").
add_library(flashcov_tools
  bench.cc
  gencity.cc
)
add_library(flashcov::tools ALIAS flashcov_tools)
target_include_directories(flashcov_tools PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flashcov_tools PUBLIC flashcov::optimize flashcov::output PRIVATE  flashcov_warnings)
