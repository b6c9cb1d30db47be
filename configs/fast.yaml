# Faster detection for upright scenes (objects standing on their base, seen from above, as in
# LINEMOD): the hemisphere of views (elevation 0-80 deg, in-plane -40..40 deg, 2,916 per object)
# instead of the whole sphere (17,136). Everything else is as in configs/default.yaml. Use with
# `cascade train --config configs/fast.yaml` (the same as `--views hemisphere`).
#
# Measured with `cascade eval --refine pso` on 12 synthetic frames of the 8 LM-O meshes each
# (2 shared cores): upright 85.4 % recall, 0.33 false detections per image, 537 ms per frame;
# the sphere DB 68.8 %, 1.92, 858 ms. Objects lying on other faces are mostly missed (34.4 %
# against 83.3 % with the sphere). See docs/DECISIONS.md.
training:
  viewpoints:
    views: hemisphere
