cascade_add_test(app_batch_test SOURCES batch_test.cc
  DEPS cascade_app cascade_eval cascade_synth cascade_pipeline cascade_templatedb cascade_templates
       cascade_io)
target_compile_definitions(app_batch_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>")
add_dependencies(app_batch_test cascade)
cascade_add_test(app_resume_kill_test SOURCES resume_kill_test.cc DEPS cascade_io)
target_compile_definitions(app_resume_kill_test PRIVATE CASCADE_BINARY="$<TARGET_FILE:cascade>")
add_dependencies(app_resume_kill_test cascade)
