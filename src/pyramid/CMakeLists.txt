cascade_add_library(pyramid
  SOURCES grid.cc train.cc match.cc pyramid_db.cc
  DEPS cascade_core cascade_render cascade_templates OpenMP::OpenMP_CXX)
