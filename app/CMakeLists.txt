add_executable(pliant main.cc run_command.cc components_command.cc render_command.cc
  number_option.cc)
target_compile_features(pliant PRIVATE cxx_std_20)
target_link_libraries(pliant PRIVATE pliant::core CLI11::CLI11 nlohmann_json::nlohmann_json)
# The calibration commands link the calibration library itself (they are programs, not scenes).
foreach(sub calibrate synth)
  if(TARGET pliant::calibration AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${sub}_command.cc")
    target_sources(pliant PRIVATE ${sub}_command.cc)
    string(TOUPPER ${sub} SUB)
    target_compile_definitions(pliant PRIVATE PLIANT_APP_HAS_${SUB})
    target_link_libraries(pliant PRIVATE pliant::calibration)
  endif()
endforeach()
install(TARGETS pliant EXPORT pliantTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
