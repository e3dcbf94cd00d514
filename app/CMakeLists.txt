add_executable(pliant main.cc run_command.cc components_command.cc render_command.cc)
target_compile_features(pliant PRIVATE cxx_std_20)
target_link_libraries(pliant PRIVATE pliant::core CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS pliant EXPORT pliantTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
