# The flashcov command line.
add_executable(flashcov main.cc)
target_link_libraries(flashcov PRIVATE flashcov::engine flashcov_warnings)
