cascade_add_library(edgelets
  SOURCES edges.cc tracing.cc codebook.cc detect.cc
  DEPS cascade_core cascade_render cascade_templates cascade_chamfer ${OpenCV_LIBS}
       OpenMP::OpenMP_CXX)
