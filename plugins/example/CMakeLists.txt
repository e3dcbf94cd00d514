# An example of a third-party Pliant plugin. It builds inside the Pliant tree and, unchanged,
# on its own against an installed Pliant:
#   cmake -S plugins/example -B build-example -DCMAKE_PREFIX_PATH=/path/to/pliant/install
cmake_minimum_required(VERSION 3.25)
project(pliant_example_plugin VERSION 1.0.0 LANGUAGES CXX)

if(NOT TARGET pliant::core)
  find_package(pliant CONFIG REQUIRED)
  include(CTest)
endif()

add_library(pliant_example SHARED src/harmonic_oscillator.cc src/plugin.cc)
target_include_directories(pliant_example PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(pliant_example PUBLIC pliant::core)
target_compile_features(pliant_example PUBLIC cxx_std_20)
# Only the entry point needs to be visible; the rest of the plugin stays private.
set_target_properties(pliant_example PROPERTIES CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)

if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(example_harmonic_oscillator_test test/harmonic_oscillator_test.cc)
  target_link_libraries(example_harmonic_oscillator_test PRIVATE pliant::core GTest::gtest_main)
  target_compile_features(example_harmonic_oscillator_test PRIVATE cxx_std_20)
  # Where the test finds the plugin: the folder the plugin library is built into.
  target_compile_definitions(example_harmonic_oscillator_test PRIVATE
    EXAMPLE_PLUGIN_DIR="$<TARGET_FILE_DIR:pliant_example>")
  add_dependencies(example_harmonic_oscillator_test pliant_example)
  gtest_discover_tests(example_harmonic_oscillator_test
    TEST_PREFIX "example_harmonic_oscillator_test." PROPERTIES LABELS unit
    DISCOVERY_TIMEOUT 60)
endif()
