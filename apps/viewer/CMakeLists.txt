# The viewer's page (README.md here): three.js and src/ bundled by esbuild into
# share/flashcov/viewer/viewer.html of the build tree, where FindViewerPage
# (engine/images/viewer.h) finds it beside build/apps/flashcov, and installed under share/.
# Without node and npm the build goes on and the `viewer` output is unavailable.
find_program(FLASHCOV_NODE node)
find_program(FLASHCOV_NPM npm)
set(page ${PROJECT_BINARY_DIR}/share/flashcov/viewer/viewer.html)
if(FLASHCOV_NODE AND FLASHCOV_NPM)
  # npm ci installs the pinned packages of package-lock.json into node_modules here (git
  # ignores it); .ci/deps runs it too, and then this is up to date.
  set(installed ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/.package-lock.json)
  add_custom_command(OUTPUT ${installed}
    COMMAND ${FLASHCOV_NPM} ci --no-audit --no-fund --loglevel=error
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
    COMMENT "npm ci (apps/viewer)")
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
  add_custom_command(OUTPUT ${page}
    COMMAND ${FLASHCOV_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${page}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${sources} ${installed}
    COMMENT "Bundling the viewer's page (esbuild)")
  add_custom_target(flashcov_viewer ALL DEPENDS ${page})
  install(FILES ${page} DESTINATION ${CMAKE_INSTALL_DATADIR}/flashcov/viewer)
else()
  file(REMOVE ${page})
  message(STATUS "node or npm not found: the viewer output is unavailable (apps/viewer/README.md)")
endif()
