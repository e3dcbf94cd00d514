# Scene-level, runner, regression and packaging tests.
pliant_add_test(NAME runner_test SOURCES runner_test.cc LIBS pliant::core nlohmann_json::nlohmann_json
  LABELS scene)
add_dependencies(runner_test pliant pliant_example testplugin_good testplugin_marker)
if(TARGET pliant_render)
  add_dependencies(runner_test pliant_render)  # --snapshot loads it
endif()
target_compile_definitions(runner_test PRIVATE
  PLIANT_EXECUTABLE="$<TARGET_FILE:pliant>"
  PLIANT_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test-plugins")

if(TARGET pliant_render AND TARGET pliant_hand)
  pliant_add_test(NAME hand_snapshot_test SOURCES hand_snapshot_test.cc LIBS pliant::render
    LABELS regression)
  add_dependencies(hand_snapshot_test pliant pliant_hand pliant_render)
  target_compile_definitions(hand_snapshot_test PRIVATE PLIANT_EXECUTABLE="$<TARGET_FILE:pliant>")
endif()

if(TARGET pliant_render AND TARGET pliant_hand AND TARGET pliant_contact)
  pliant_add_test(NAME contact_snapshot_test SOURCES contact_snapshot_test.cc LIBS pliant::render
    LABELS regression)
  add_dependencies(contact_snapshot_test pliant pliant_hand pliant_render pliant_contact pliant_fem)
  target_compile_definitions(contact_snapshot_test PRIVATE PLIANT_EXECUTABLE="$<TARGET_FILE:pliant>")
endif()

pliant_add_test(NAME registry_test SOURCES registry_test.cc LIBS pliant::core LABELS unit)
add_dependencies(registry_test pliant)
target_compile_definitions(registry_test PRIVATE PLIANT_EXECUTABLE="$<TARGET_FILE:pliant>")

# Regression: each bundled scene, run for a fixed number of steps, must match its reference
# state. Refresh on purpose with scripts/refresh-references.sh.
function(pliant_add_scene_regression name scene steps tolerance)
  add_test(NAME regression_${name}
    COMMAND ${CMAKE_COMMAND} -DPLIANT=$<TARGET_FILE:pliant> -DSCENE=${PROJECT_SOURCE_DIR}/${scene}
      -DSTEPS=${steps} -DREFERENCE=${CMAKE_CURRENT_SOURCE_DIR}/reference/${name}.json
      -DTOL=${tolerance} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/regression_${name}.json
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(regression_${name} PROPERTIES LABELS regression)
endfunction()
# One line per scene in reference/scenes.txt (name, scene, steps, tolerance), shared with the
# refresh script. FEM scenes allow 1e-9 (OpenBLAS may sum in another order on another
# machine); the others must agree to 1e-12.
file(STRINGS reference/scenes.txt regression_lines)
foreach(line ${regression_lines})
  string(REPLACE " " ";" fields "${line}")
  list(GET fields 0 name)
  list(GET fields 1 scene)
  list(GET fields 2 steps)
  list(GET fields 3 tolerance)
  pliant_add_scene_regression(${name} ${scene} ${steps} ${tolerance})
endforeach()

# Packaging: install the build, then build and test plugins/example out of tree against it.
add_test(NAME install_out_of_tree_plugin
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree_plugin.sh ${CMAKE_BINARY_DIR}
    ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/out-of-tree)
set_tests_properties(install_out_of_tree_plugin PROPERTIES LABELS slow TIMEOUT 900)

# No file of the build, the tests, the scripts or the scenes names a path outside the repository.
add_test(NAME self_contained COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/self_contained.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(self_contained PROPERTIES LABELS unit SKIP_RETURN_CODE 77)
