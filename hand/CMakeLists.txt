find_package(urdfdom REQUIRED)
find_package(NLopt REQUIRED)
file(GLOB hand_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
# tinyxml2 (found at the top level) gives the URDF's line numbers for error messages.
pliant_add_module(NAME hand SOURCES ${hand_sources}
  PUBLIC_DEPS pliant::core Eigen3::Eigen
  PRIVATE_DEPS urdfdom::urdfdom_model NLopt::nlopt tinyxml2::tinyxml2)
# The S5FH data (URDFs, STL meshes, synergy CSV, GPL LICENSE) travels with the library.
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pliant/hand)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE hand LIBS NLopt::nlopt)
endif()
pliant_add_module_benchmarks(MODULE hand)
