find_package(NLopt REQUIRED)
# Boost.Math (header-only): Brent's minimiser in src/profile.cc.
find_package(Boost 1.74 REQUIRED)
# PCL is slow to compile: only src/clouds_pcl.cc includes its headers.
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search sample_consensus segmentation
  filters registration)
file(GLOB calibration_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
if(NOT calibration_sources)
  return()  # module being written: nothing to build yet
endif()
pliant_add_module(NAME calibration SOURCES ${calibration_sources}
  PUBLIC_DEPS pliant::fem pliant::render pliant::core Eigen3::Eigen
  PRIVATE_DEPS NLopt::nlopt nlohmann_json::nlohmann_json Boost::headers ${PCL_LIBRARIES})
target_include_directories(pliant_calibration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pliant_calibration PRIVATE ${PCL_DEFINITIONS})
# PLplot (its Cairo memory device) only in src/plot_plplot.cc: the calibration's plots.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
target_link_libraries(pliant_calibration PRIVATE PkgConfig::PLPLOT)
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE calibration LIBS nlohmann_json::nlohmann_json)
  # CalculiX controls (test support, never installed): recordings whose truth CalculiX computes
  # (tools/ccx_control.h); the generator `pliant_ccx_controls` and its test.
  add_library(pliant_ccx_control STATIC tools/ccx_control.cc)
  target_compile_features(pliant_ccx_control PUBLIC cxx_std_20)
  target_include_directories(pliant_ccx_control PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/tools")
  target_link_libraries(pliant_ccx_control PUBLIC pliant::calibration pliant_fem_calculix
    PRIVATE nlohmann_json::nlohmann_json)
  add_executable(pliant_ccx_controls tools/ccx_controls.cc)
  target_compile_features(pliant_ccx_controls PRIVATE cxx_std_20)
  target_link_libraries(pliant_ccx_controls PRIVATE pliant_ccx_control CLI11::CLI11)
  target_link_libraries(calibration_ccx_controls_test PRIVATE pliant_ccx_control)
endif()
pliant_add_module_benchmarks(MODULE calibration)
