cascade_add_library(peers SOURCES peers.cc
  DEPS cascade_core cascade_io cascade_render cascade_templates cascade_hashing cascade_templatedb cascade_pyramid
       cascade_pso cascade_pipeline cascade_eval ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
