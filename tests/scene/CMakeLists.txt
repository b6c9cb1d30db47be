cascade_add_test(scene_test SOURCES scene_test.cc DEPS cascade_scene)
