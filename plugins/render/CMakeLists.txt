find_package(PNG REQUIRED)
find_package(assimp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
file(GLOB render_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
pliant_add_module(NAME render SOURCES ${render_sources}
  PUBLIC_DEPS pliant::core Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::OSMESA PNG::PNG assimp::assimp)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE render)
endif()
pliant_add_module_benchmarks(MODULE render)
