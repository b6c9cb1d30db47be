# Faster detection: at most 25 candidate templates per window instead of the paper's 100.
# Everything else is as in configs/default.yaml. Use with any command: --config configs/fast.yaml
#
# Measured with bench/bench_detect against the defaults in the same session (2 shared cores,
# CPU ms per frame over all threads): parts 9, 5, 8 with clutter, 16 frames: 1 object 466 vs 574
# at the same recall (15/16) and false detections (0.12 per frame); 8 objects 1,949 vs 2,570,
# recall 42/48 vs 44/48, false detections 0.56 vs 0.81. LM-O meshes, 10 frames: 1 object 310 vs
# 327 (9/10 both); 8 objects 1,057 vs 1,977, recall 25/30 vs 23/30, false detections 4.0 vs 4.7.
# The right view of an object gets only 3-8 of about 80 valid tables' votes, so the ranks beyond
# the first 25 are mostly chance matches, but not always.
hashing:
  max_candidates: 25           # N (paper: 100)
