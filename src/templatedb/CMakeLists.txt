cascade_add_library(templatedb
  SOURCES template_db.cc train.cc
  DEPS cascade_core cascade_render cascade_templates cascade_hashing OpenMP::OpenMP_CXX)
