# The peer runners (cv::linemod, PPF and the cascade on the same frames) behind bench_peers: a
# benchmark library, not a module of the detector.
add_library(cascade_peers STATIC peers/peers.cc)
target_include_directories(cascade_peers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cascade_peers PUBLIC cascade_core cascade_io cascade_render cascade_templates
  cascade_hashing cascade_templatedb cascade_pyramid cascade_pso cascade_pipeline cascade_eval ${OpenCV_LIBS}
  OpenMP::OpenMP_CXX)

file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cc)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${CASCADE_ALL_LIBS} CLI11::CLI11 OpenMP::OpenMP_CXX)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endforeach()
target_link_libraries(bench_peers PRIVATE cascade_peers)

if(CASCADE_BUILD_TESTS)
  cascade_add_test(peers_test SOURCES peers/peers_test.cc DEPS cascade_peers cascade_synth cascade_io)
endif()
