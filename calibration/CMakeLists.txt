find_package(NLopt REQUIRED)
# PCL is slow to compile: only src/clouds_pcl.cc includes its headers.
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search sample_consensus segmentation
  filters registration)
file(GLOB calibration_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
if(NOT calibration_sources)
  return()  # module being written: nothing to build yet
endif()
pliant_add_module(NAME calibration SOURCES ${calibration_sources}
  PUBLIC_DEPS pliant::fem pliant::render pliant::core Eigen3::Eigen
  PRIVATE_DEPS NLopt::nlopt nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_include_directories(pliant_calibration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pliant_calibration PRIVATE ${PCL_DEFINITIONS})
# OpenCV (core, imgproc) only in src/plot_opencv.cc: the convergence plot.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
target_link_libraries(pliant_calibration PRIVATE opencv_core opencv_imgproc)
target_include_directories(pliant_calibration SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE calibration LIBS nlohmann_json::nlohmann_json)
endif()
pliant_add_module_benchmarks(MODULE calibration)
