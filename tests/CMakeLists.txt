# Unit tests mirror the modules (gtest_discover_tests).
include(GoogleTest)
set(FLASHCOV_TEST_SOURCES
  test_model.cc
  test_measure.cc
  test_mesh_io.cc
  test_scene.cc
  test_task_points.cc
  test_world_part.cc
  test_occlusion.cc
  test_evaluator.cc
  test_kernels.cc
  test_buffer.cc
  test_cli.cc
  test_outputs.cc
  test_select_outputs.cc
  test_output_files.cc
  test_hostile_cli.cc
  test_formats.cc
  test_gencity.cc
  test_bench.cc
  test_gradient.cc
  test_optimizer.cc
  test_images.cc
  test_hostile.cc
  test_progress.cc
  test_presets.cc
  test_setup_check.cc
  test_citygml.cc
  test_crs.cc
  test_geo.cc
  test_viewer.cc
)
# The job progress line is the command line's (apps/); its test links it directly.
add_executable(flashcov_tests ${FLASHCOV_TEST_SOURCES} ${PROJECT_SOURCE_DIR}/apps/job_progress.cc)
target_link_libraries(flashcov_tests PRIVATE flashcov::engine GTest::gtest_main flashcov_warnings)
target_link_libraries(flashcov_tests PRIVATE ${OpenCV_LIBS})  # test_images.cc decodes PNGs
target_link_libraries(flashcov_tests PRIVATE GDAL::GDAL)  # test_crs.cc, test_geo.cc (GeoTIFF, GeoJSON)
find_package(ZLIB REQUIRED)
target_link_libraries(flashcov_tests PRIVATE ZLIB::ZLIB)  # test_viewer.cc inflates viewer_data.js
target_compile_definitions(flashcov_tests PRIVATE
  FLASHCOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FLASHCOV_BINARY="$<TARGET_FILE:flashcov>"
  FLASHCOV_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
add_dependencies(flashcov_tests flashcov)
gtest_discover_tests(flashcov_tests DISCOVERY_TIMEOUT 60)

# The C++ API through the shared libflashcov and its public header alone, as a user's program.
if(FLASHCOV_LIBRARY)
  add_executable(flashcov_api_tests test_api.cc)
  target_link_libraries(flashcov_api_tests PRIVATE flashcov::flashcov GTest::gtest_main
                        flashcov_warnings)
  target_compile_definitions(flashcov_api_tests PRIVATE FLASHCOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(flashcov_api_tests DISCOVERY_TIMEOUT 60)
endif()

# The Python module's pytest suite (tests/python), with the module and the command line of this
# build tree.
if(TARGET flashcov_python)
  add_test(NAME Python.Suite
           COMMAND ${FLASHCOV_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(Python.Suite PROPERTIES TIMEOUT 900 ENVIRONMENT
    "FLASHCOV_BINARY=$<TARGET_FILE:flashcov>;FLASHCOV_PYTHON_DIR=${FLASHCOV_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()

# The viewer in Debian's Chromium through playwright-core (tests/viewer, tests/README.md
# "Viewer"): skipped (exit 77) where Chromium or playwright-core is missing, and without node.
foreach(scene delft linz_district)
  if(FLASHCOV_NODE AND FLASHCOV_NPM)
    add_test(NAME Viewer.${scene}
             COMMAND ${FLASHCOV_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.mjs
                     --flashcov $<TARGET_FILE:flashcov>
                     --scene ${PROJECT_SOURCE_DIR}/data/scenes/${scene}.yaml
                     --out ${CMAKE_CURRENT_BINARY_DIR}/viewer/${scene})
  else()
    add_test(NAME Viewer.${scene} COMMAND sh -c "echo 'SKIP: the build found no node'; exit 77")
  endif()
  set_tests_properties(Viewer.${scene} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endforeach()

# flashcov under mpirun against the plain run (tests/mpi/mpi_test.sh), when the build has MPI:
# byte-identical outputs at 1, 2, 3 (and on Delft 4) ranks, with the whole world on every rank
# and with each rank holding its part (evaluate with and without --gradient, the gradient
# method, the line search, stale visibility with an early stop, and greedy), the optimizer's outputs at 2, and a failing rank that
# stops every rank. Skipped (77) where mpirun is absent.
if(MPI_C_FOUND)
  set(mpi_test bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh)
  set(scenes ${PROJECT_SOURCE_DIR}/data/scenes)
  # 4 ranks on Delft: a rank's halo BVH beside a segment along a roof's edge plane
  # (occlusion/README.md, "Hits the BVH cannot cull").
  foreach(n 1 2 3 4)
    add_test(NAME Mpi.DelftSameOutputs.np${n}
             COMMAND ${mpi_test} same $<TARGET_FILE:flashcov> ${n} ${scenes}/delft.yaml)
  endforeach()
  foreach(n 2 3)
    add_test(NAME Mpi.LinzDistrictSameOutputs.np${n}
             COMMAND ${mpi_test} same $<TARGET_FILE:flashcov> ${n} ${scenes}/linz_district.yaml)
  endforeach()
  # Each rank holding its part of the world (evaluate of the sums' outputs and the maps).
  foreach(n 1 2 3 4)
    add_test(NAME Mpi.DelftParts.np${n}
             COMMAND ${mpi_test} parts $<TARGET_FILE:flashcov> ${n} ${scenes}/delft.yaml)
  endforeach()
  foreach(n 2 3)
    add_test(NAME Mpi.LinzDistrictParts.np${n}
             COMMAND ${mpi_test} parts $<TARGET_FILE:flashcov> ${n} ${scenes}/linz_district.yaml)
  endforeach()
  # --gradient from parts: the frozen sums of every part's blocks, added in block order.
  foreach(n 2 3)
    add_test(NAME Mpi.DelftPartsGradient.np${n}
             COMMAND ${mpi_test} parts $<TARGET_FILE:flashcov> ${n} ${scenes}/delft.yaml
                     --gradient)
  endforeach()
  # The gradient method from parts: the control law, and the line search (FrozenH, trials).
  foreach(n 2 3)
    add_test(NAME Mpi.DelftOptimizeParts.np${n}
             COMMAND ${mpi_test} optimize-parts $<TARGET_FILE:flashcov> ${n} ${scenes}/delft.yaml
                     --duration 1)
  endforeach()
  add_test(NAME Mpi.LineSearchParts.np3
           COMMAND ${mpi_test} optimize-parts $<TARGET_FILE:flashcov> 3
                   ${CMAKE_CURRENT_SOURCE_DIR}/mpi/delft_line_search.yaml --duration 0.5)
  add_test(NAME Mpi.StaleStopParts.np2
           COMMAND ${mpi_test} optimize-parts $<TARGET_FILE:flashcov> 2
                   ${CMAKE_CURRENT_SOURCE_DIR}/mpi/delft_stale.yaml --duration 1)
  add_test(NAME Mpi.LinzDistrictOptimizeParts.np2
           COMMAND ${mpi_test} optimize-parts $<TARGET_FILE:flashcov> 2
                   ${scenes}/linz_district.yaml --duration 1)
  # Greedy picks from parts, refined: gains and rows from every part's blocks.
  foreach(n 2 3)
    add_test(NAME Mpi.DelftGreedyParts.np${n}
             COMMAND ${mpi_test} optimize-parts $<TARGET_FILE:flashcov> ${n}
                     ${CMAKE_CURRENT_SOURCE_DIR}/mpi/delft_greedy.yaml --method greedy
                     --duration 0.5)
  endforeach()
  add_test(NAME Mpi.OptimizePartsRankThatFailsInABlockStopsAll
           COMMAND ${mpi_test} fail-block-optimize $<TARGET_FILE:flashcov> ${scenes}/delft.yaml
                   --outputs report,trajectory --duration 1)
  # Surface classes: a rank's halo may reach the whole block.
  add_test(NAME Mpi.CityGmlParts.np2
           COMMAND ${mpi_test} parts $<TARGET_FILE:flashcov> 2 ${scenes}/citygml_block.yaml
                   --may-hold-all)
  add_test(NAME Mpi.PartsRankThatCannotReadItsMeshStopsAll
           COMMAND ${mpi_test} fail-mesh $<TARGET_FILE:flashcov> ${scenes}/delft.yaml
                   --outputs report)
  add_test(NAME Mpi.OptimizeRootThatFailsWritingAMapStopsAll
           COMMAND ${mpi_test} fail-root-write-optimize $<TARGET_FILE:flashcov>
                   ${scenes}/delft.yaml --outputs report,heatmap --duration 0.5)
  add_test(NAME Mpi.PartsRankThatFailsInAMapStopsAll
           COMMAND ${mpi_test} fail-map $<TARGET_FILE:flashcov> ${scenes}/delft.yaml
                   --outputs report,heatmap,sensor_maps)
  add_test(NAME Mpi.PartsRankThatFailsInABlockStopsAll
           COMMAND ${mpi_test} fail-block $<TARGET_FILE:flashcov> ${scenes}/delft.yaml
                   --outputs report)
  add_test(NAME Mpi.GradientSameTrajectory.np2
           COMMAND ${mpi_test} optimize $<TARGET_FILE:flashcov> 2 ${scenes}/paper_sim.yaml
                   --duration 5)
  add_test(NAME Mpi.GreedySamePicks.np2
           COMMAND ${mpi_test} optimize $<TARGET_FILE:flashcov> 2
                   ${CMAKE_CURRENT_SOURCE_DIR}/mpi/greedy.yaml --method greedy)
  add_test(NAME Mpi.RankThatCannotReadItsMeshStopsAll
           COMMAND ${mpi_test} fail-mesh $<TARGET_FILE:flashcov> ${scenes}/delft.yaml)
  add_test(NAME Mpi.RankThatFailsInABlockStopsAll
           COMMAND ${mpi_test} fail-block $<TARGET_FILE:flashcov> ${scenes}/delft.yaml)
  set_tests_properties(
    Mpi.DelftSameOutputs.np1 Mpi.DelftSameOutputs.np2 Mpi.DelftSameOutputs.np3
    Mpi.DelftSameOutputs.np4
    Mpi.LinzDistrictSameOutputs.np2 Mpi.LinzDistrictSameOutputs.np3 Mpi.GradientSameTrajectory.np2
    Mpi.GreedySamePicks.np2 Mpi.RankThatCannotReadItsMeshStopsAll Mpi.RankThatFailsInABlockStopsAll
    Mpi.DelftParts.np1 Mpi.DelftParts.np2 Mpi.DelftParts.np3 Mpi.DelftParts.np4
    Mpi.PartsRankThatFailsInAMapStopsAll Mpi.OptimizeRootThatFailsWritingAMapStopsAll
    Mpi.LinzDistrictParts.np2 Mpi.LinzDistrictParts.np3 Mpi.CityGmlParts.np2
    Mpi.PartsRankThatCannotReadItsMeshStopsAll
    Mpi.PartsRankThatFailsInABlockStopsAll
    Mpi.DelftPartsGradient.np2 Mpi.DelftPartsGradient.np3 Mpi.DelftOptimizeParts.np2
    Mpi.DelftOptimizeParts.np3 Mpi.LineSearchParts.np3 Mpi.LinzDistrictOptimizeParts.np2
    Mpi.OptimizePartsRankThatFailsInABlockStopsAll Mpi.DelftGreedyParts.np2
    Mpi.DelftGreedyParts.np3 Mpi.StaleStopParts.np2
    PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS mpi)
endif()
