cascade_add_library(pipeline SOURCES pipeline.cc
  DEPS cascade_core cascade_io cascade_render cascade_templates cascade_hashing cascade_templatedb cascade_prefilter
       cascade_verify cascade_pso cascade_final cascade_pyramid cascade_edgelets OpenMP::OpenMP_CXX)
