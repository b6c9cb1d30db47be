cascade_add_library(app SOURCES batch.cc
  DEPS cascade_core cascade_io cascade_eval cascade_templatedb cascade_pipeline)
