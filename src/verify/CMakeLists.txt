cascade_add_library(verify SOURCES verify.cc DEPS cascade_core cascade_templates cascade_scene OpenMP::OpenMP_CXX)
