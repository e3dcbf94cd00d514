# libFuzzer target for the XML scene loader (clang only): -DPLIANT_BUILD_FUZZERS=ON.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PLIANT_BUILD_FUZZERS needs clang (use the 'fuzz' preset)")
endif()
add_executable(scene_loader_fuzz scene_loader_fuzz.cc)
target_compile_features(scene_loader_fuzz PRIVATE cxx_std_20)
target_link_libraries(scene_loader_fuzz PRIVATE pliant::core)
target_compile_options(scene_loader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(scene_loader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
# The library under test is instrumented too, so coverage guides the fuzzer into it.
target_compile_options(pliant_core PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
target_link_options(pliant_core PRIVATE -fsanitize=address,undefined)

# The PLY reader of recordings, built from its source file so that neither PCL nor the rest of
# the calibration module has to be compiled with the fuzzer's instrumentation.
add_executable(ply_reader_fuzz ply_reader_fuzz.cc "${PROJECT_SOURCE_DIR}/calibration/src/ply.cc")
target_compile_features(ply_reader_fuzz PRIVATE cxx_std_20)
target_include_directories(ply_reader_fuzz PRIVATE "${PROJECT_SOURCE_DIR}/calibration/include"
  "${PROJECT_SOURCE_DIR}/fem/include")
target_link_libraries(ply_reader_fuzz PRIVATE pliant::core Eigen3::Eigen)
target_compile_options(ply_reader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(ply_reader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
