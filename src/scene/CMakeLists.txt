cascade_add_library(scene SOURCES scene.cc DEPS cascade_core cascade_templates OpenMP::OpenMP_CXX)
