cascade_add_library(prefilter SOURCES prefilter.cc DEPS cascade_core cascade_scene OpenMP::OpenMP_CXX)
