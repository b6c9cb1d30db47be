cascade_add_test(eval_metrics_test SOURCES metrics_test.cc
  DEPS cascade_eval cascade_synth cascade_render cascade_io)
