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
  if(NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/src/qp.cc")
    # Until the QP solver lands, the tests that do not call it still link and run.
    file(GLOB inverse_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc")
    foreach(src ${inverse_tests})
      get_filename_component(stem ${src} NAME_WE)
      target_link_options(inverse_${stem} PRIVATE -Wl,--allow-shlib-undefined)
    endforeach()
  endif()
endif()
pliant_add_module_benchmarks(MODULE inverse)
