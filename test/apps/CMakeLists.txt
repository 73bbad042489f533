find_package(nlohmann_json 3 REQUIRED)
locus_add_test(test_cli SOURCES test_cli.cpp test_cli_formats.cpp test_cli_lines.cpp
                        test_cli_mesh.cpp test_cli_run.cpp
               DEPENDS locus::io locus::synth nlohmann_json::nlohmann_json LABELS apps)
target_compile_definitions(test_cli PRIVATE LOCUS_TOOL="$<TARGET_FILE:locus_tool>")
add_dependencies(test_cli locus_tool)
