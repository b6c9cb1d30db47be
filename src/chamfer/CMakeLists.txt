cascade_add_library(chamfer
  SOURCES templates.cc tree.cc match.cc
  DEPS cascade_core cascade_render cascade_templates ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
