find_package(CHOLMOD REQUIRED)
find_package(assimp REQUIRED)
find_package(Gmsh REQUIRED)
file(GLOB fem_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
pliant_add_module(NAME fem SOURCES ${fem_sources}
  PUBLIC_DEPS pliant::core Eigen3::Eigen
  PRIVATE_DEPS CHOLMOD::CHOLMOD assimp::assimp Gmsh::Gmsh Threads::Threads)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE fem)
endif()
pliant_add_module_benchmarks(MODULE fem)
