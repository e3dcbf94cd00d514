find_package(urdfdom REQUIRED)
find_package(NLopt REQUIRED)
file(GLOB hand_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
pliant_add_module(NAME hand SOURCES ${hand_sources}
  PUBLIC_DEPS pliant::core Eigen3::Eigen
  PRIVATE_DEPS urdfdom::urdfdom_model NLopt::nlopt)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE hand LIBS NLopt::nlopt)
endif()
pliant_add_module_benchmarks(MODULE hand)
