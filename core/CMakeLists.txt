file(GLOB core_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
pliant_add_module(NAME core SOURCES ${core_sources}
  PUBLIC_DEPS Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS}
  PRIVATE_DEPS tinyxml2::tinyxml2 nlohmann_json::nlohmann_json)
target_compile_definitions(pliant_core PRIVATE
  PLIANT_INSTALL_LIBDIR="${CMAKE_INSTALL_FULL_LIBDIR}")
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE core)
endif()

if(BUILD_TESTING)
  # Test plugins (not named libpliant_*, so `pliant components` does not pick them up).
  foreach(p good bad_api no_entry marker)
    add_library(testplugin_${p} MODULE test/plugins/${p}.cc)
    target_link_libraries(testplugin_${p} PRIVATE pliant::core)
    set_target_properties(testplugin_${p} PROPERTIES PREFIX "lib"
      LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/test-plugins")
    add_dependencies(core_plugin_test testplugin_${p})
  endforeach()
  target_compile_definitions(core_plugin_test PRIVATE
    PLIANT_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test-plugins"
    PLIANT_INSTALL_LIBDIR="${CMAKE_INSTALL_FULL_LIBDIR}")
endif()
