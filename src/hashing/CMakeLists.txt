cascade_add_library(hashing
  SOURCES tables.cc vote.cc
  DEPS cascade_core cascade_templates OpenMP::OpenMP_CXX)
