# Every option of `cascade train`, `detect`, `demo`, `synth` and `eval`, with its default. Any
# command accepts this whole file with --config; a key that no section knows is an error.
# Command-line flags override the file. Lengths in mm, angles in degrees (keys ending in _deg),
# images in px.
# "Paper" is Hodan et al. 2015 (texture-less detection by hashing and PSO), Appendix A.

training:                      # templates/templates.h TrainingOptions (paper Sec. III, V-A)
  template_size: 108           # px, square template (paper: 108 x 108)
  grid_size: 12                # reference grid points per side for hashing (paper: 12 x 12)
  entry_grid_scale: 1.063      # the grid also sampled at 1/k and k about the centre, for scale-tolerant hash entries (1 = off)
  num_normal_features: 100     # surface-normal feature points (paper: 100)
  num_gradient_features: 100   # colour-gradient feature points (paper: 100)
  min_feature_spacing: 1.4142135623730951  # px, smallest spacing between features (sqrt 2: no two are 4-neighbours)
  spacing_shrink: 0.8          # spacing shrinks by this factor until enough points are found
  normal_min_edge_distance: 2.0  # px, normal features this far from mask border / depth edges
  contour_band: 2.0            # px, gradient features within this distance of the contour
  strong_gradient: 40.0        # Sobel magnitude preferred for gradient features
  depth_edge_fraction: 0.3     # theta_e = this x smallest diameter (paper Sec. III-A: 30 %)
  batch_size: 256              # templates rendered per batch (memory bound)
  viewpoints:                  # any pose: 476 directions x 36 in-plane = 17,136 per object
    views: sphere              # preset, applied first, then the keys below override it: sphere |
                               # hemisphere (LINEMOD: elevation 0-80 deg, in-plane -40..40 deg, grid
                               # 10 deg: 2,916 per object; give it without the keys below)
    sampler: sphere            # sphere (evenly spread) | grid (azimuth x elevation) | icosphere
    view_step_deg: 10          # sphere: between neighbouring directions
    azimuth_step_deg: 10       # grid
    elevation_min_deg: -90
    elevation_max_deg: 90
    elevation_step_deg: 10     # grid
    inplane_min_deg: -180
    inplane_max_deg: 180       # a whole circle holds 180 once
    inplane_step_deg: 10
    icosphere_subdivisions: 3  # icosphere sampler only
    use_symmetries: true       # views equal under the declared symmetries are trained once
  normals:                     # least-squares normals from depth, shared with detection
    radius: 2                  # half window: 2 = 5 x 5 px
    max_depth_difference: 20.0 # mm, discontinuity guard
    min_valid: 6               # fewest valid neighbours for a normal
  gradients:                   # colour gradients, shared with detection
    magnitude_threshold: 20.0  # Sobel magnitude on 8-bit channels (a 1-level step reads 4)
    blur_size: 5               # Gaussian kernel before Sobel (0 = none)

hashing:                       # hashing/tables.h HashingOptions, vote.h VoteOptions (Sec. III-B)
  num_candidates: 5000         # m, random triplets generated (paper: 5000)
  num_tables: 100              # |H|, kept by greedy joint entropy (paper: 100)
  depth_bins: 5                # equal-frequency bins per relative depth, 1-11 (paper: 5)
  selection_templates: 4096    # templates the entropy selection is computed on
  saturation_bits: 0.001       # joint-entropy gain below which a new table group starts
  seed: 1
  min_votes: 3                 # v (paper: 3)
  max_candidates: 10           # N (paper: 100; 10 with the full-pose DB, see docs/DECISIONS.md)
  min_vote_ratio: 0.6          # candidates below this fraction of the window's most votes dropped (0 = off)
  entry_depth_margin: 3.0      # mm, multi-entry (training, stored in the DB): a template whose
                               # relative depth is this close to a depth-bin boundary is entered
                               # in both bins (0 = the paper's one bin per table)
  entry_normal_margin_deg: 12  # multi-entry likewise for grid normals near a normal-bin boundary
  min_tables_per_template: 12  # reachability (training): tables are replaced by triplets on the
  max_coverage_tables: 40      # least-entered templates until each is in this many (at most 40)
  scaled_entry_bin_fraction: 0.002  # training: the scaled grids' keys enter only bins that then hold at most this fraction of all templates
  normal_probe_margin_deg: 0   # multi-probe (detection): scene normals this close to a boundary
                               # probe both bins; 0 when the DB's entry_normal_margin_deg is not
  depth_probe_margin: 0        # mm, multi-probe for relative depths; 0 when entry_depth_margin
                               # is not
  max_bin_fraction: 0.002      # a probed bin holding more than this fraction of all templates
  min_capped_bin: 100          # (and more than this many) does not vote (not in the paper; 1 = off)
  votes_per_table: 0.07        # a template in n tables needs max(v, round(0.07 n)) votes
                               # (not in the paper; 0 = the fixed v)
  depth_gate: 0.5              # window votes for an object only if its central depth is within
                               # test I's band widened by depth_gate x bounding radius (0 = off)

pyramid:                       # pyramid/pyramid.h PyramidOptions (template pyramid paper); stored in each pyramid file
  max_levels: 5                # levels built (the search may use fewer)
  batch_size: 256              # templates rendered per batch
  grid:                        # pose grid of level 1: latitude, longitude, radius, in-plane
    latitude_min_deg: 0        # inclusive
    latitude_max_deg: 90       # exclusive (the pole is left out)
    latitude_step_deg: 3
    longitude_step_deg: 5      # cyclic over 360
    radius_min: 500.0          # mm, inclusive
    radius_max: 680.0          # mm, inclusive
    radius_step: 30.0          # mm
    inplane_min_deg: 0         # min = max: no in-plane dimension
    inplane_max_deg: 0
    inplane_step_deg: 10
  features:
    num_gradient_features: 63  # on the silhouette contour (paper: 63)
    use_normals: false         # surface normals as a second modality (false = LINE2D)
    num_normal_features: 63    # inside the silhouette
    normal_min_contour_distance: 3.0  # px
    min_feature_spacing: 1.0   # px, least spacing
    spacing_shrink: 0.8        # spacing shrinks by this until enough features are found
    edges: canny               # canny (paper's thin edges) | thick (LINE2D)
    canny_low: 20.0            # hysteresis thresholds, Sobel magnitude units
    canny_high: 50.0
    gradients:
      magnitude_threshold: 20.0
      blur_size: 5
    normals:
      radius: 2
      max_depth_difference: 20.0
      min_valid: 6
  search:                      # coarse-to-fine search (detect.pyramid_levels and detect.pyramid_max_results override the first and last at detection)
    num_levels: 3
    spread: [7, 11, 15, 15, 15]          # px per level (paper)
    thresholds: [0.80, 0.75, 0.60, 0.50, 0.50]  # score per level (paper)
    num_tracked: 4             # candidates tracked to the next level (paper: 4)
    window_step: 4             # px, lattice of positions
    track_radius: 12           # px, children searched around the parent's position
    max_results: 100

scales:                        # pipeline/pipeline.h ScaleOptions (paper Sec. V-A)
  num_larger: 4                # fixed set (auto_range false): 4 larger, 4 smaller
  num_smaller: 4
  factor: 1.2                  # ratio of neighbouring scales (paper: 1.2)
  auto_range: true             # scales from Z_t and the frame's depths
  min_depth: 300.0             # mm, nearest distance considered
  max_depth: 2500.0            # mm, farthest distance considered (objects are looked for within [min_depth, max_depth])
  min_window: 24.0             # px, smallest window side
  step: 5                      # template px between windows (paper: 5 px)
  min_step: 2                  # frame px, smallest step at small scales
  border_overhang: 0.25        # of the window side a window may reach beyond the image border (0 = inside only, the paper)

prefilter:                     # prefilter/prefilter.h (paper Sec. III-A)
  min_edge_fraction: 0.3       # of the least template edge count (paper: 30 %)
  reference_depth: 1000.0      # mm, theta_e grows with depth beyond this (0 = constant)

verify:                        # verify/verify.h VerifyOptions (paper Sec. III-C)
  theta_c: 0.6                 # fraction of matching feature points (paper: 60 %)
  neighbourhood: 5             # template px (paper: 5 x 5)
  depth_k: 0.05                # test IV: |d - d_m| < k D (paper: 0.05)
  hue_tolerance: 15.0          # test V, OpenCV hue units (0..180)
  min_saturation: 60           # test V: below this a colour counts as achromatic
  min_value: 40                # test V: below this a colour is dark (black)
  achromatic_light: 120        # test V: from this an achromatic colour is light; dark and light do not match (256 = off)
  dim_value: 20                # test V: a chromatic colour also matches a saturated pixel of close hue down to this value (shadow; 256 = off)
  silhouette_fraction: 0.1     # test VI (not in the paper): contour points on depth edges
  silhouette_edge: 6.0         # test VI: mm per pixel step of a depth edge (at 1 m)
  sequential_z: 3.5           # test III: shuffled reading, rejected every 10 features below a just-passing candidate by this many s.d. (not in the paper; 0 = exact exit only)
  test_size: true              # I
  test_normals: true           # II
  test_gradients: true         # III
  test_depth: true             # IV
  test_color: true             # V
  test_silhouette: true        # VI

nms:                           # paper Sec. III-D
  iou_threshold: 0.5
  across_objects: true
  containment: 0.5             # same object: also removed at this overlap of the smaller box (not in the paper; 0 = off)
  weak_across_objects: false   # a candidate below detect.min_score removes other objects' candidates (the paper's order: true)

detect:
  min_score: 0.8               # normalised score m / 4 below which detections are dropped
  max_detections: 0            # 0 = all
  objects: []                  # obj_ids to detect (empty = all in the DB)
  refine: none                 # none | pso | pso+ceres
  candidates: hashing          # hashing (paper) | pyramid | exhaustive (template pyramid, LINE2D)
  pyramid_levels: 3            # pyramid search height (pyramid paper: 3)
  pyramid_max_results: 20      # pyramid matches kept per object and frame
  normals_along_rays: false    # scene normals turned with their viewing rays before hashing and test II

hypotheses:                    # pipeline/pipeline.h HypothesisOptions (with refinement and final verification)
  per_place: 3                 # the NMS winner and up to 2 suppressed candidates of its place refined (1 where the winner was below detect.min_score and handed the place on)
  min_rotation_deg: 20         # each at least this far in rotation from the others
  stop_score: 0.85             # no further hypothesis once one's final score reaches this
  min_initial_score: 0.2       # not refined when the final score at the template's pose is below (at most final.min_score)
  inherited_min_initial_score: 0.4  # the same where the NMS winner was below detect.min_score and handed the place on
  fallbacks: 3                 # when the first is screened out, up to this many other candidates of its place (best m first) are screened in turn, the first passing refined in its stead (0 = none)
  fallback_min_initial_score: 0.4  # their screen (at most final.min_score)
  min_coarse_score: 0.0        # a refinement is abandoned after its coarse PSO stage when the final score there is below (at most final.min_score; 0 = off, 0.3 halves the refinement on real clutter)
  by_verify_score: false       # true: threshold before the NMS, a place's candidates best m first (more found on synthetic frames, more false on real clutter)
  best_m_first: true           # a place's hypotheses best m / 4 first; false: the NMS winner (best m a s) first, then the members in NMS order

final:                         # final/final.h FinalVerifyOptions: final verification at the output pose (after Vidal et al. 2018)
  enabled: true                # runs after refinement (--refine pso or pso+ceres)
  depth_k: 0.05                # depth agrees within depth_k x diameter (test IV's k)
  min_depth_tolerance: 5.0     # mm, at least this tolerance
  edge_distance: 2             # px beyond the contour where the scene must step back (unknown depth and the image border are left out)
  normal_angle_deg: 30         # normals agree within this angle
  min_visible_fraction: 0.3    # unoccluded share of the rendered pixels with known depth
  min_silhouette: 0.2          # least share of the contour beyond which the scene steps back
  surround_ring_from: 4        # px beyond the silhouette: the ring of surroundings fitted by up to two planes
  surround_ring_to: 16         # px
  surround_plane_tolerance: 4.0  # mm at 1 m, growing with the square of the depth beyond
  surround_min_share: 0.2      # least share of the ring on a plane
  penetration_depth_k: 0.2     # a vertex is behind a plane by more than this x the least box extent
  min_penetration_depth: 5.0   # mm, and at least twice the plane tolerance
  max_penetration: 0.3         # most share of the model behind a plane flush with its visible surface
  max_violations: 0.15         # most share of the visible rendered pixels with the scene clearly behind, at polished poses (pso+ceres; 1 = off)
  min_score: 0.4               # final score = m/4 x (depth x normals x colour agreement) (detect --min-score)
  stride: 2                    # px grid of the rendered pixels scored
  iou_threshold: 0.5           # NMS on the final score, always across objects
  max_explained: 0.5           # and a detection goes when this share of its agreeing pixels agrees with a kept one's

pso:                           # pso/pso.h PsoOptions, the fast configuration (paper Sec. IV)
  particles: 16                # paper: 100
  generations: 24              # paper: 100
  inertia: 0.7298              # Clerc & Kennedy (2002) constriction
  cognitive: 1.49618
  social: 1.49618
  velocity_clamp: 0.5          # fraction of the search half-width
  translation_range: 25.0      # mm, half-size of the search box per axis
  rotation_range_deg: 14.89690 # half-size per Euler angle (0.26 rad)
  depth_threshold: 20.0        # d_T, mm (paper: 20 mm)
  box_inflation: 0.25          # box b grown by this fraction per side
  obb_margin: 10.0             # mm around B_i
  median_kernel: 5             # px (paper: 5 x 5)
  edge_threshold: 10.0         # mm, scene depth edges E
  strides: [1]                 # render strides per stage (when grid_samples is empty)
  grid_samples: [10, 20]       # samples across the object per stage, coarse to fine
  stall_generations: 5         # stage ends after this many generations without progress
  stall_tolerance: 0.002
  convergence_radius: 0.0      # 0 = off
  polish:                      # Ceres point-to-plane (refine: pso+ceres)
    rounds: 3
    solver_iterations: 5
    loss_scale: 5.0            # mm, Cauchy loss
    max_distance: 20.0         # mm
    max_translation: 20.0      # mm, a polish moving the pose farther is rejected (0 = no limit)
    max_rotation_deg: 11.45915590261646  # likewise for the rotation (0.2 rad; 0 = no limit)

edgelets:                      # edgelets/edgelets.h: RGB-only edgelet constellations (Appendix B); px at 320x240, x2 at VGA
  view_step_deg: 15            # view directions over the sphere, one in-plane rotation each
  object_sizes_px: [100.0, 260.0]  # the diameter's projections at training, px at 640x480 (each direction at each)
  crease_angle_deg: 30         # view edges: silhouette, creases, depth jumps
  depth_jump_mm: 10.0
  verify_points: 150           # edge points per view for the verification
  interior_points: 100         # points inside the silhouette, away from model edges
  interior_margin_px: 3.0
  max_bucket: 4000             # keys with more entries are dropped
  edges:
    blur_sigma: 1.0            # Canny on each colour channel
    canny_low: 40.0
    canny_high: 90.0
    structured_model: ""       # OpenCV contrib's structured edge model (model.yml.gz); empty = Canny
    structured_threshold: 0.05 # the paper's
    length_px: 8.0             # edgelet length (paper: 8 px)
    min_support: 0.6           # fraction of the length in edge pixels
    max_rms_px: 1.0            # straightness
    max_edgelets: 6000
  tracing:
    path_deg: [-46.237694, -124.503729, 164.324296, 156.818549]   # the fixed path (MOD v1.2: -0.807, -2.173, 2.868, 2.737 rad)
    stripe_width_px: 9.0       # paper: 9 px
    min_distance_px: 5.0       # paper: 5-150 px between consecutive edgelets
    max_distance_px: 150.0
    alpha_step_deg: 0.5        # Hough columns (paper: 0.5 deg)
    r_step_px: 1.0             # Hough rows (paper: 1 px)
    bounce: 2                  # training: every one of the 2 closest per step
    detect_bounce: 2           # detection: one of the 2 closest, at random (seeded)
    traces: 4                  # detection traces per start and sense
    hough: true                # false: exhaustive stripes (for comparison)
  descriptor:
    phi_bins: 8                # relative orientations over 180 deg
    delta_log_step: 0.4        # ln(distance ratio) bin
    delta_log_max: 2.0         # |ln(distance ratio)| clamped here
  detect:                      # detection (RGB only; the candidates below share it)
    cluster_cell_px: 6.0       # votes of one place: anchor cell
    cluster_scale: 0.15        # ln(scale) bin
    cluster_angle_deg: 15      # rotation bin
    max_screened: 8000         # places of most votes screened by point score and colour
    max_verified: 600          # best screened places verified
    min_votes: 2
    tolerance_px: 2.0          # point score 1 - d / tolerance
    refine_rounds: 12          # local search of position, rotation, scale
    clutter_weight: 0.5        # score x (1 - weight x interior points on scene edges)
    colour_weight: 0.5         # and x (1 - weight x interior points of another colour than the model's)
    colour_hue_tolerance_deg: 20
    min_score: 0.5
    nms_iou: 0.5               # boxes of one object
    nms_iou_objects: 0.8       # boxes of different objects
    min_scale: 0.25            # of the training size
    max_scale: 4.0
    max_detections: 0          # 0 = all
  candidates:                  # detect --candidates edgelets with depth: hypotheses for tests I-VI
    min_score: 0.3
    max_detections: 100

inspect:                       # chamfer/chamfer.h InspectOptions: cascade inspect (von Bank, Woehler et al.)
  tolerance_deg: 1.5           # verdict: every relative angle within this of the reference
  tolerance_mm: 2.0            # and the x and y position within this
  templates:                   # edge templates rendered from CAD
    crease_angle_deg: 30       # a crease: neighbouring normals differ by more
    depth_jump_mm: 10.0        # a self-occlusion edge: neighbouring depths differ by more
    texture_edges: false       # Canny edges of the vertex colours as well
    texture_canny_low: 30.0
    texture_canny_high: 70.0
    max_points: 200            # edge points per template
    min_points: 20             # fewer: the view is refused
  tree:                        # the template hierarchy (Gavrila & Philomin)
    branching: 8
    max_top_nodes: 64
    annealing_moves_per_node: 40
    initial_temperature: 0.5   # px of the objective
    cooling: 0.95
    seed: 1
  match:
    truncation_px: 12.0        # distances truncated here (clutter)
    search_radius_mm: 10.0     # the part within this of the reference spot
    distance_tolerance: 0.03   # the distance known to 3 % (paper)
    top_step_px: 4             # position grid of the top level, halved per level
    num_best: 30               # n_b of the pose interpolation (paper: 30)
    weight_power: 2.0          # interpolation weights 1 / distance^p
    max_distance_px: 4.0       # not found beyond
    prune_factor: 1.0
    edges:                     # Canny of the image, each colour channel
      blur_sigma: 1.0
      canny_low: 40.0
      canny_high: 90.0

synth:                         # synth/synth.h SynthOptions (cascade synth)
  num_scenes: 1
  frames_per_scene: 10
  seed: 1
  object_ids: []               # empty = all targets
  targets_per_scene: 8
  instances_per_target: 1
  upright: false               # true: targets stand on their model -z face
  distractor_parts: 3
  distractor_boxes: 3
  distractor_cylinders: 2
  clutter_size_min_mm: 30.0
  clutter_size_max_mm: 120.0
  walls: 0                     # real frames' surroundings (cascade synth --surroundings real: 2 walls, a large box, distractors 5 / 4 / 3)
  wall_height_min_mm: 60.0     # walls on consecutive sides of the placement area, as a bin's sides or a desk's back wall
  wall_height_max_mm: 300.0
  wall_gap_max_mm: 150.0       # beyond the placement area
  wall_thickness_mm: 20.0
  large_boxes: 0               # boxes among the objects
  large_box_min_mm: 120.0
  large_box_max_mm: 300.0
  object_gap_mm: 5.0
  max_occlusion: 0.5
  max_camera_tries: 40
  camera_distance_min_mm: 400.0
  camera_distance_max_mm: 1500.0
  camera_elevation_min_deg: 20.0
  camera_elevation_max_deg: 80.0
  camera_roll_max_deg: 15.0
  principal_point_jitter_px: 0   # a camera per image: principal point moved within +-px per frame
  look_at_jitter_mm: 20.0
  light_cone_deg: 60.0
  light_min: 0.55
  light_max: 0.9
  ambient_min: 0.15
  ambient_max: 0.4
  texture_contrast: 0.35
  plane_texture_cell_mm: 15.0
  background_texture_cell_px: 12.0

noise:                         # synth/synth.h NoiseOptions (Kinect v1, Nguyen et al. 2012)
  enabled: true
  axial_a_mm: 1.2              # sigma_z = a + b (z - z0)^2
  axial_b_mm: 1.9
  axial_z0_m: 0.4
  axial_grazing_mm: 0.1
  lateral_sigma_px: 0.8
  discontinuity_min_mm: 15.0
  discontinuity_relative: 0.03
  edge_band_px: 2
  edge_dropout: 0.3
  projector_shadow: true
  projector_baseline_mm: 75.0
  quantize_disparity: true
  disparity_subpixel: 8.0
  max_incidence_deg: 78.0
  random_dropout: 0.003
  dark_value: 40.0             # grey value (0-255) below which a surface is dark
  dark_dropout: 0.0            # probability that a dark pixel loses its depth (0 = off)
  min_depth_mm: 400.0
  max_depth_mm: 4000.0
  rgb_noise_sigma: 3.0
  rgb_blur_sigma_px: 0.6

eval:                          # eval/eval.h EvalOptions (paper Sec. V-A; BOP'19 challenge)
  km: [0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50]  # k_m, fractions of the
                               # diameter: correct when the pose error < k_m d (paper Fig. 6 top)
  km_highlight: 0.10           # k_m of the paper's Table I, shown first and in bold
  max_model_points: 8000       # mesh vertices used for ADD/ADI/MSSD/MSPD (fixed-stride subsample)
  vsd_taus: [5, 10, 15, 20, 25, 30, 35, 40, 45, 50]  # mm, VSD misalignment tolerances (BOP'19)
  vsd_delta: 15.0              # mm, VSD visibility tolerance (BOP'19)
  vsd_thresholds: [0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50]  # on the VSD error
  compute_vsd: true            # VSD needs the scene depth and two renders per estimate
  mssd_thresholds: [0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50]  # x diameter
  mspd_thresholds: [5, 10, 15, 20, 25, 30, 35, 40, 45, 50]  # px at 640 px width (x width / 640)
  false_positive_km: 0.10      # a detection farther than this x diameter from every instance of
                               # its object is a false positive
