find_package(nlohmann_json 3 REQUIRED)
locus_add_test(test_cli SOURCES test_cli.cpp test_cli_formats.cpp test_cli_lines.cpp
                        test_cli_mesh.cpp test_cli_run.cpp test_cli_bad_input.cpp
                        test_cli_tiles.cpp
               DEPENDS locus::io locus::synth nlohmann_json::nlohmann_json LABELS apps)
target_compile_definitions(test_cli PRIVATE LOCUS_TOOL="$<TARGET_FILE:locus_tool>")
add_dependencies(test_cli locus_tool)
# pcl_viewer opens the outputs of locus run (skipped, code 77, without
# pcl_viewer or xvfb-run).
add_test(NAME pcl_viewer_opens_run_outputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pcl_viewer_opens.sh
                 $<TARGET_FILE:locus_tool> ${CMAKE_CURRENT_BINARY_DIR}/pcl_viewer_work)
set_tests_properties(pcl_viewer_opens_run_outputs PROPERTIES LABELS apps TIMEOUT 300
                     SKIP_RETURN_CODE 77)
