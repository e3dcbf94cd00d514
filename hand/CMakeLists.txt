find_package(urdfdom REQUIRED)
find_package(NLopt REQUIRED)
file(GLOB hand_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
# tinyxml2 (found at the top level) gives the URDF's line numbers for error messages.
pliant_add_module(NAME hand SOURCES ${hand_sources}
  PUBLIC_DEPS pliant::core Eigen3::Eigen
  PRIVATE_DEPS urdfdom::urdfdom_model NLopt::nlopt tinyxml2::tinyxml2)
# Where SchunkHand finds the shipped S5FH data: the source tree, then the install tree.
target_compile_definitions(pliant_hand PRIVATE
  PLIANT_HAND_SOURCE_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/s5fh"
  PLIANT_HAND_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/pliant/hand/s5fh")
# The S5FH data (URDFs, STL meshes, synergy CSV, GPL LICENSE) travels with the library.
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pliant/hand)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE hand LIBS NLopt::nlopt)
  # The scene test loads the plugin as a user does, from the folder it is built into.
  target_compile_definitions(hand_components_test PRIVATE
    HAND_PLUGIN_DIR="$<TARGET_FILE_DIR:pliant_hand>")
endif()
pliant_add_module_benchmarks(MODULE hand)
