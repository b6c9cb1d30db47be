cascade_add_library(options SOURCES options.cc
  DEPS cascade_core cascade_io cascade_templates cascade_hashing cascade_pyramid cascade_pipeline
       cascade_synth cascade_eval)
