# libFuzzer targets (clang only): -DPLIANT_BUILD_FUZZERS=ON, as the 'asan' preset sets. Each
# target is listed in targets.txt with its seed corpus, which scripts/test.sh (a few seconds
# each) and scripts/fuzz.sh (long runs) read.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PLIANT_BUILD_FUZZERS needs clang (use the 'asan' preset)")
endif()

# The libraries under test are instrumented for coverage, so it guides the fuzzer into them.
foreach(lib pliant_core pliant_fem pliant_inverse pliant_hand pliant_calibration)
  if(TARGET ${lib})
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
    target_link_options(${lib} PRIVATE -fsanitize=address,undefined)
  endif()
endforeach()

# pliant_add_fuzzer(NAME [SOURCE file.cc] LIBS ...): SOURCE defaults to NAME.cc.
function(pliant_add_fuzzer name)
  cmake_parse_arguments(ARG "" "SOURCE" "LIBS" ${ARGN})
  if(NOT ARG_SOURCE)
    set(ARG_SOURCE ${name}.cc)
  endif()
  add_executable(${name} ${ARG_SOURCE})
  target_compile_features(${name} PRIVATE cxx_std_20)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

pliant_add_fuzzer(scene_loader_fuzz LIBS pliant::core)
pliant_add_fuzzer(state_json_fuzz LIBS pliant::core)
pliant_add_fuzzer(gmsh_mesh_fuzz SOURCE tet_mesh_fuzz.cc LIBS pliant::fem)
pliant_add_fuzzer(vtk_mesh_fuzz SOURCE tet_mesh_fuzz.cc LIBS pliant::fem)
target_compile_definitions(vtk_mesh_fuzz PRIVATE PLIANT_FUZZ_VTK)
if(TARGET pliant_inverse)
  pliant_add_fuzzer(trajectory_csv_fuzz LIBS pliant::inverse)
endif()
if(TARGET pliant_hand)
  pliant_add_fuzzer(urdf_fuzz LIBS pliant::hand)
endif()
if(TARGET pliant_calibration)
  pliant_add_fuzzer(ply_reader_fuzz LIBS pliant::calibration)
  pliant_add_fuzzer(recording_fuzz LIBS pliant::calibration)
endif()
