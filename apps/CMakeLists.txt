find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(locus_tool
  locus/main.cpp
  locus/app.cpp
  locus/signals.cpp
  locus/cmd_info.cpp
  locus/cmd_synth.cpp
  locus/cmd_curvature.cpp
  locus/cmd_outliers.cpp
  locus/cmd_denoise.cpp
  locus/cmd_directions.cpp
  locus/cmd_lines.cpp
  locus/cmd_mesh.cpp
  locus/cmd_run.cpp
  locus/cmd_render.cpp
  locus/cmd_tile.cpp
  locus/cmd_merge.cpp
  locus/tiles.cpp
  locus/render_pictures.cpp
  locus/eval_lines.cpp
  locus/eval_mesh.cpp
  locus/report_json.cpp)
set_target_properties(locus_tool PROPERTIES OUTPUT_NAME locus
                                            RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
target_link_libraries(locus_tool PRIVATE locus::locus locus::render CLI11::CLI11 nlohmann_json::nlohmann_json)
locus_set_warnings(locus_tool)
install(TARGETS locus_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
