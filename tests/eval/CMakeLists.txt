cascade_add_test(eval_metrics_test SOURCES metrics_test.cc
  DEPS cascade_eval cascade_synth cascade_render cascade_io)
cascade_add_test(eval_batch_test SOURCES batch_test.cc
  DEPS cascade_eval cascade_synth cascade_pipeline cascade_templatedb cascade_templates cascade_io)
target_compile_definitions(eval_batch_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>")
add_dependencies(eval_batch_test cascade)
