# flashcov::occlusion — the ray-casting backend. The only folder that includes Embree.
add_library(flashcov_occlusion
  occlusion.cc
)
add_library(flashcov::occlusion ALIAS flashcov_occlusion)
target_include_directories(flashcov_occlusion PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flashcov_occlusion PUBLIC flashcov::sensors PRIVATE embree flashcov_warnings)
