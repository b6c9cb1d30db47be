cascade_add_library(final SOURCES final.cc DEPS cascade_core cascade_render cascade_pso cascade_verify)
