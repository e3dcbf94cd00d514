# FCL's config pulls libccd (GJK/EPA) and octomap in as its own dependencies.
find_package(fcl 0.7 REQUIRED CONFIG)
file(GLOB contact_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
pliant_add_module(NAME contact SOURCES ${contact_sources}
  PUBLIC_DEPS pliant::core pliant::fem pliant::inverse Eigen3::Eigen
  PRIVATE_DEPS fcl)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE contact)
endif()
pliant_add_module_benchmarks(MODULE contact LIBS pliant::hand)
