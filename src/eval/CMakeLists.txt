cascade_add_library(eval SOURCES pose_errors.cc scores.cc records_io.cc report.cc detection2d.cc misses.cc
  DEPS cascade_core cascade_io cascade_render)
