cascade_add_test(peers_test SOURCES peers_test.cc
  DEPS cascade_peers cascade_synth cascade_io)
