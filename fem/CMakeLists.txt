find_package(CHOLMOD REQUIRED)
find_package(assimp REQUIRED)
find_package(Gmsh REQUIRED)
file(GLOB fem_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
pliant_add_module(NAME fem SOURCES ${fem_sources}
  PUBLIC_DEPS pliant::core Eigen3::Eigen
  PRIVATE_DEPS CHOLMOD::CHOLMOD assimp::assimp Gmsh::Gmsh Threads::Threads)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE fem)
  # CalculiX harness (test support, never installed): writes a deck, runs `ccx`, reads the
  # displacements; linked into every test/calculix*_test.cc, which compare against CalculiX.
  add_library(pliant_fem_calculix STATIC test/calculix.cc)
  target_compile_features(pliant_fem_calculix PUBLIC cxx_std_20)
  target_include_directories(pliant_fem_calculix PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/test")
  target_link_libraries(pliant_fem_calculix PUBLIC pliant::fem)
  file(GLOB calculix_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test/calculix*_test.cc")
  foreach(src ${calculix_tests})
    get_filename_component(stem ${src} NAME_WE)
    target_link_libraries(fem_${stem} PRIVATE pliant_fem_calculix)
  endforeach()
endif()
pliant_add_module_benchmarks(MODULE fem)
