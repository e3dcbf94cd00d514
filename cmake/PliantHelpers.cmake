# Helpers shared by Pliant's modules and by out-of-tree plugins (installed with the package).
include_guard(GLOBAL)

# pliant_add_module(NAME <name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...] [NO_INSTALL])
# One shared library `pliant_<name>` (alias `pliant::<name>`), which is also a plugin that
# `<RequiredPlugin name="<name>"/>` loads. Public headers live in `include/pliant/<name>/`.
function(pliant_add_module)
  cmake_parse_arguments(ARG "NO_INSTALL" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target pliant_${ARG_NAME})
  add_library(${target} SHARED ${ARG_SOURCES})
  add_library(pliant::${ARG_NAME} ALIAS ${target})
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF EXPORT_NAME ${ARG_NAME})
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/include")
    target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  if(NOT ARG_NO_INSTALL)
    install(TARGETS ${target} EXPORT pliantTargets
      LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
      ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
    if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/include")
      install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
    endif()
  endif()
endfunction()

# pliant_add_test(NAME <name> SOURCES ... [LIBS ...] [LABELS ...])
# A GoogleTest executable registered with CTest, one CTest test per TEST().
function(pliant_add_test)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_compile_features(${ARG_NAME} PRIVATE cxx_std_20)
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${ARG_NAME} PRIVATE
    PLIANT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PLIANT_DATA_DIR="${PROJECT_SOURCE_DIR}/calibration/data"
    PLIANT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  include(GoogleTest)
  # Tests are named <executable>.<Suite>.<Test>, so `ctest -R '^fem_'` selects a module.
  gtest_discover_tests(${ARG_NAME}
    TEST_PREFIX "${ARG_NAME}."
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}"
    PROPERTIES LABELS "${ARG_LABELS}"
    DISCOVERY_TIMEOUT 60)
endfunction()

# pliant_add_module_tests(MODULE <name> [LIBS ...] [LABELS ...])
# One test executable per `test/*_test.cc` file of a module.
function(pliant_add_module_tests)
  cmake_parse_arguments(ARG "" "MODULE" "LIBS;LABELS" ${ARGN})
  file(GLOB test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc")
  foreach(src ${test_sources})
    get_filename_component(stem ${src} NAME_WE)
    pliant_add_test(NAME ${ARG_MODULE}_${stem} SOURCES ${src}
      LIBS pliant::${ARG_MODULE} ${ARG_LIBS} LABELS ${ARG_LABELS})
  endforeach()
endfunction()

# pliant_add_module_benchmarks(MODULE <name> [LIBS ...])
# One Google Benchmark executable per `bench/*_bench.cc` file, and a ctest entry (label bench)
# that runs it once quickly so benchmarks cannot rot; figures come from running them by hand.
function(pliant_add_module_benchmarks)
  cmake_parse_arguments(ARG "" "MODULE" "LIBS" ${ARGN})
  if(NOT PLIANT_BUILD_BENCHMARKS)
    return()
  endif()
  file(GLOB bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench/*_bench.cc")
  foreach(src ${bench_sources})
    get_filename_component(stem ${src} NAME_WE)
    set(target ${ARG_MODULE}_${stem})
    add_executable(${target} ${src})
    target_compile_features(${target} PRIVATE cxx_std_20)
    target_link_libraries(${target} PRIVATE pliant::${ARG_MODULE} ${ARG_LIBS} benchmark::benchmark)
    target_compile_definitions(${target} PRIVATE
      PLIANT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PLIANT_DATA_DIR="${PROJECT_SOURCE_DIR}/calibration/data"
      PLIANT_BINARY_DIR="${PROJECT_BINARY_DIR}")
    add_test(NAME ${target}_smoke COMMAND ${target} --benchmark_min_time=0.01)
    set_tests_properties(${target}_smoke PROPERTIES LABELS bench)
  endforeach()
endfunction()
