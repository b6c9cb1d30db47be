cascade_add_test(cli_test SOURCES cli_test.cc DEPS cascade_io)
target_compile_definitions(cli_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>")
add_dependencies(cli_test cascade)
cascade_add_test(cli_demo_test SOURCES demo_test.cc DEPS cascade_io)
target_compile_definitions(cli_demo_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>"
  CASCADE_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/configs/default.yaml")
add_dependencies(cli_demo_test cascade)
cascade_add_test(cli_bad_input_corpus_test SOURCES bad_input_corpus_test.cc DEPS cascade_io)
target_compile_definitions(cli_bad_input_corpus_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>")
add_dependencies(cli_bad_input_corpus_test cascade)
cascade_add_test(cli_inspect_test SOURCES inspect_cli_test.cc
  DEPS cascade_chamfer cascade_synth cascade_io nlohmann_json::nlohmann_json)
target_compile_definitions(cli_inspect_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>")
add_dependencies(cli_inspect_test cascade)
cascade_add_test(cli_edgelets_test SOURCES edgelets_cli_test.cc
  DEPS cascade_io nlohmann_json::nlohmann_json)
target_compile_definitions(cli_edgelets_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>")
add_dependencies(cli_edgelets_test cascade)
