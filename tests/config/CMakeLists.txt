cascade_add_test(config_test SOURCES config_test.cc DEPS cascade_io)
cascade_add_test(default_config_test SOURCES default_config_test.cc
  DEPS cascade_options)
target_compile_definitions(default_config_test PRIVATE
  CASCADE_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/configs/default.yaml"
  CASCADE_FAST_CONFIG="${PROJECT_SOURCE_DIR}/configs/fast.yaml")
