cascade_add_test(eval_metrics_test SOURCES metrics_test.cc
  DEPS cascade_eval cascade_synth cascade_render cascade_io)
cascade_add_test(eval_detection2d_test SOURCES detection2d_test.cc DEPS cascade_eval)
