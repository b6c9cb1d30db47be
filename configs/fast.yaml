# Faster detection for upright scenes (objects standing on their base, seen from above, as in
# LINEMOD): the hemisphere of views (elevation 0-80 deg, in-plane -40..40 deg, 2,916 per object)
# instead of the whole sphere (17,136). Everything else is as in configs/default.yaml. Use with
# `cascade train --config configs/fast.yaml` (the same as `--views hemisphere`).
#
# Measured with `cascade eval --refine pso` on 12 synthetic frames of the 8 LM-O meshes each
# (2 shared cores): upright 80.2 % recall and 0.42 false detections per image against 67.7 % and
# 2.50 for the sphere DB; objects lying on other faces are mostly missed (33.3 % against 81.2 %).
# On the real frames of bench_real it takes 668 ms per frame against 1,273. See docs/DECISIONS.md.
training:
  viewpoints:
    views: hemisphere
