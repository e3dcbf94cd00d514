file(GLOB core_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
pliant_add_module(NAME core SOURCES ${core_sources}
  PUBLIC_DEPS Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS}
  PRIVATE_DEPS tinyxml2::tinyxml2 nlohmann_json::nlohmann_json)
target_compile_definitions(pliant_core PRIVATE
  PLIANT_INSTALL_LIBDIR="${CMAKE_INSTALL_FULL_LIBDIR}")
if(BUILD_TESTING)
  pliant_add_module_tests(MODULE core)
endif()
