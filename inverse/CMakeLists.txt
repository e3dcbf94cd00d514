file(GLOB inverse_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
if(NOT inverse_sources)
  return()  # module being written: nothing to build yet
endif()
pliant_add_module(NAME inverse SOURCES ${inverse_sources}
  PUBLIC_DEPS pliant::fem pliant::core Eigen3::Eigen
  PRIVATE_DEPS Threads::Threads)
if(BUILD_TESTING)
  find_package(NLopt REQUIRED)
  # NLopt: an independent optimiser the QP tests compare against.
  pliant_add_module_tests(MODULE inverse LIBS NLopt::nlopt)
endif()
pliant_add_module_benchmarks(MODULE inverse)
