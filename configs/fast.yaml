# Faster detection: at most 25 candidate templates per window instead of the paper's 100.
# Everything else is as in configs/default.yaml. Use with any command: --config configs/fast.yaml
#
# Measured with bench/bench_detect (16 synthetic frames, parts 9, 5, 8 with clutter): the same
# recall as N = 100, fewer false detections, and about half the CPU time of verification. The
# right view of an object gets only 3-8 of about 80 valid tables' votes, so the ranks beyond
# the first 25 are mostly chance matches.
hashing:
  max_candidates: 25           # N (paper: 100)
