# Faster detection: at most 25 candidate templates per window instead of the paper's 100.
# Everything else is as in configs/default.yaml. Use with any command: --config configs/fast.yaml
#
# Measured with bench/bench_detect (16 synthetic frames, parts 9, 5, 8 with clutter): 1 object
# 405 vs 685 CPU ms per frame at the same recall (15/16); 8 objects 1,688 vs 2,343 CPU ms, recall
# 40/48 vs 43/48; false detections 0.31 vs 0.38 and 0.75 vs 0.94 per frame. On the LM-O meshes
# 118 vs 156 ms per frame for 1 object (2 cores) at equal recall. The right view of an object gets
# only 3-8 of about 80 valid tables' votes, so the ranks beyond the first 25 are mostly chance
# matches, but not always.
hashing:
  max_candidates: 25           # N (paper: 100)
