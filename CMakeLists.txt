cmake_minimum_required(VERSION 3.25)
project(pliant VERSION 0.1.0 LANGUAGES CXX C
  DESCRIPTION "FEM-based deformation control of soft objects with robot hands")

include(GNUInstallDirs)
include(CTest)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(PliantHelpers)

option(PLIANT_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(PLIANT_BUILD_BENCHMARKS "Build Google Benchmark targets" ON)

# Build-tree layout mirrors the install tree so plugins are found beside the executable.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tinyxml2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
endif()
if(PLIANT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(core)
# calibration draws through the render plugin (visibility, residual pictures): after it.
foreach(module fem inverse hand plugins/render calibration plugins/contact)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt")
    add_subdirectory(${module})
  endif()
endforeach()
add_subdirectory(plugins/example)
add_subdirectory(app)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

# Package config so out-of-tree plugins can find_package(pliant CONFIG REQUIRED).
include(CMakePackageConfigHelpers)
install(EXPORT pliantTargets NAMESPACE pliant:: FILE pliantTargets.cmake
  DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/pliant")
configure_package_config_file(cmake/pliantConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/pliantConfig.cmake"
  INSTALL_DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/pliant")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/pliantConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/pliantConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/pliantConfigVersion.cmake"
  cmake/PliantHelpers.cmake
  DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/pliant")

# The component reference page, generated from the registry (tests/registry_test checks it).
add_custom_target(docs-components
  COMMAND sh -c "$<TARGET_FILE:pliant> components --markdown > ${PROJECT_SOURCE_DIR}/docs/components.md"
  DEPENDS pliant
  COMMENT "Regenerating docs/components.md from the registry")

if(PLIANT_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
