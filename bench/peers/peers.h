// Side-by-side benchmark against the peers in OpenCV contrib: cv::linemod (LINEMOD, colour
// gradients + depth normals, Hinterstoisser et al.) and cv::ppf_match_3d (Drost et al. point pair
// features with ICP). The peers are linked from the installed OpenCV, never copied.
//
// Every method runs on the same frames with the same loaded objects and is scored with the
// project's evaluation (src/eval: ADD, ADI for symmetric objects, recognition at k_m):
//   cascade          this project's Detector with hashing candidates and PSO refinement;
//   cascade-pyramid  the same Detector with the template pyramid as candidate generator;
//   linemod          cv::linemod::getDefaultLINEMOD() trained on the project's rendered views
//                    (SampleViewpoints, the Embree renderer, the training distance Z_t of each
//                    object); the best match per object gives the template's rotation turned onto
//                    the viewing ray of the matched centre, at the depth measured at the
//                    template's depth features (as InitialPose does for the cascade);
//   linemod+pso      that pose refined by the project's PSO (pso/pso.h RefinePose);
//   ppf              cv::ppf_match_3d::PPF3DDetector on the scene cloud back-projected from the
//                    depth image (pixel stride, normals by computeNormalsPC3d), model cloud from
//                    the mesh vertices and normals, best of its poses after its ICP.
// Time per frame is the wall time of everything a method does with a frame (scene features,
// matching, pose, refinement), not loading it.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/frame.h"
#include "core/object_model.h"
#include "io/io.h"
#include "pipeline/pipeline.h"
#include "pso/pso.h"
#include "pyramid/pyramid.h"
#include "templatedb/templatedb.h"
#include "templates/templates.h"

namespace cascade {

// One frame of the benchmark with its ground truth and targets.
struct PeerFrame {
  int scene_id = 0;
  int im_id = 0;
  RgbdFrame frame;
  std::vector<GtInstance> gt;
  std::vector<GtInfo> gt_info;
  std::vector<Target> targets;  // of this image (all objects)
};

// The first `max_frames` images (scene and image order; <= 0: all) of the split that hold a
// target of one of `objects` (empty: any).
std::vector<PeerFrame> LoadPeerFrames(const std::filesystem::path& dataset,
                                      const std::vector<int>& objects, int max_frames,
                                      const std::string& split = "test");

enum class PeerMethod { kCascadeHashing, kCascadePyramid, kLinemod, kPpf, kLinemod3, kPpfDrost };
// "cascade", "cascade-pyramid", "linemod" (its run also yields "linemod+pso"), "ppf",
// "linemod-3z" (every view at three distances: the nearest and farthest of the frames' ground
// truth and their geometric mean; also "linemod-3z+pso"), "ppf-drost" (Drost et al.'s sampling:
// 0.05 d for the model and the scene alike, every 5th scene point a reference point; the scene's
// dominant plane removed by RANSAC).
std::string ToString(PeerMethod method);
PeerMethod ParsePeerMethod(const std::string& text);
std::vector<PeerMethod> AllPeerMethods();

struct PeerOptions {
  // Views of the cascade's templates and of LINEMOD's (the same viewpoints, renderer and Z_t):
  // the hemisphere by default, as the peer frames are upright.
  TrainingOptions training = [] {
    TrainingOptions t;
    t.viewpoints = ViewpointOptions::Hemisphere();
    return t;
  }();
  HashingOptions hashing;
  // The cascade's detector (candidates and refine are set per method: PSO for both).
  DetectorOptions detector;
  // The pyramid of cascade-pyramid; the bench widens its radius range to the frames' distances.
  PyramidOptions pyramid;
  // PSO of the cascade (detector.pso is replaced by it) and of linemod+pso.
  PsoOptions pso = PsoOptions::Fast();
  // LINEMOD: similarity threshold (percent) of cv::linemod::Detector::match, and the border (px)
  // around the 108 px template crop that the training views are rendered with.
  float linemod_threshold = 80.0f;
  int linemod_render_border = 20;
  // PPF: model sampling and distance steps relative to the diameter, scene reference-point step
  // and the scene's quantisation relative to its bounding box (match()'s arguments), pixel stride
  // of the scene cloud, neighbours of the normal estimation, poses kept for ICP, ICP iterations.
  // Drost et al. sample at 0.05; OpenCV 4.6 trains the LM-O ape in 27 s there, 2.3 s at 0.07
  // (2 shared cores), hence 0.07.
  double ppf_sampling_step = 0.07;
  double ppf_distance_step = 0.05;
  double ppf_scene_sample_step = 1.0 / 5.0;
  double ppf_scene_distance = 0.015;
  int ppf_pixel_stride = 4;
  int ppf_normal_neighbours = 8;
  // Pose clustering of the votes (Drost et al.): translation within this fraction of the
  // diameter and rotation within this geodesic angle (rad; the 12 deg angle step of 30 bins).
  double ppf_cluster_position = 0.1;
  double ppf_cluster_rotation = 2.0 * 3.14159265358979323846 / 30.0;
  int ppf_icp_poses = 5;
  int ppf_icp_iterations = 50;
  // ppf-drost: Drost et al.'s model sampling (fraction of the diameter), and scene points within
  // ppf_plane_threshold of the dominant plane removed (mm).
  double ppf_drost_sampling_step = 0.05;
  double ppf_plane_threshold = 10.0;
  // Recognition threshold (fraction of the diameter).
  double km = 0.10;
  // Trained cascade DBs and pyramids are read from / written to this folder (empty: no cache).
  std::filesystem::path cache;
  std::string cache_tag = "full";  // part of the cache file names (the training options)
  bool progress = false;
};

// One method's result with one set of loaded objects.
struct PeerRun {
  std::string method;
  std::vector<int> loaded;  // obj_ids whose templates / models were loaded
  int frames = 0;
  int targets = 0;               // target instances of the loaded objects
  int correct = 0;               // pose error < km * diameter
  double rate = 0.0;             // mean over objects of the per-object rate (the paper's "Average")
  double pooled = 0.0;           // correct / targets
  int estimates = 0;             // poses returned (all frames)
  double setup_s = 0.0;          // training, or loading from the cache
  std::vector<double> frame_ms;  // wall time per frame
  long peak_rss_kb = 0;          // filled by the caller (child process) or as a delta in-process
  double MsPerFrame() const;
};

// Runs one method on `frames` with `loaded` (the models of the loaded objects, in order). The
// linemod method returns two runs (linemod, linemod+pso: the same matches, the second's time
// adds the refinement); the others one.
std::vector<PeerRun> RunPeerMethod(PeerMethod method, const std::vector<ObjectModel>& loaded,
                                   const std::vector<PeerFrame>& frames,
                                   const PeerOptions& options);

// Writes peers.csv (every run), peers.md (one table: the runs with the most objects loaded, time
// per frame also as a ratio to linemod's, plus time per frame for each loaded-object count) and
// scaling.png (time per frame vs objects loaded, one line per method) under `out` (created).
void WritePeerReport(const std::filesystem::path& out, const std::vector<PeerRun>& runs,
                     const std::string& setup_note);

// Reads and writes one run as a line of text (the bench's child processes).
std::string SerializePeerRun(const PeerRun& run);
PeerRun ParsePeerRun(const std::string& line);

// A pose with the votes behind it (a PPF vote's pose, or a cluster of them).
struct VotedPose {
  Rigid3d pose;  // cam_from_model
  double votes = 0;
};

// Drost et al.'s pose clustering, applied to cv::ppf_match_3d's votes: poses by descending votes
// join the first cluster whose first pose is within `max_translation` (mm) and `max_angle` (rad,
// geodesic angle of the relative rotation); a cluster's pose is the vote-weighted mean of its
// members (quaternions sign-aligned to the first), its votes their sum. Clusters by descending
// votes.
std::vector<VotedPose> ClusterVotedPoses(std::vector<VotedPose> poses, double max_translation,
                                         double max_angle);

// Peak resident set size of this process (getrusage ru_maxrss, kB).
long PeakRssKb();

}  // namespace cascade
