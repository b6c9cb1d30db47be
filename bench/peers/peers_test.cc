// The peer benchmark's core on a few synthetic frames of one LM-O object with coarse templates:
// every method (cascade with hashing and with the pyramid, cv::linemod with and without PSO,
// cv::ppf_match_3d) returns poses on the same frames, and the report files are written.
#include "peers/peers.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "io/io.h"
#include "synth/synth.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180;

Rigid3d PoseAt(const Eigen::Vector3d& axis, double angle, const Eigen::Vector3d& t) {
  Rigid3d p;
  p.rotation = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  p.translation = t;
  return p;
}

// Drost et al.'s clustering of PPF votes: near poses merge into a vote-weighted mean with summed
// votes; poses far apart in translation, or rotated by the same angle about another axis (which
// OpenCV's own clustering merges, comparing angles alone), stay apart.
TEST(Peers, PoseClusteringMergesNearPosesOnly) {
  const Eigen::Vector3d t(10, -20, 800), z = Eigen::Vector3d::UnitZ();
  std::vector<VotedPose> poses = {
      {PoseAt(z, 0.50, t), 10},
      {PoseAt(z, 0.54, t + Eigen::Vector3d(4, 0, 0)), 30},  // the strongest vote
      {PoseAt(z, 0.46, t - Eigen::Vector3d(0, 4, 0)), 20},
      {PoseAt(Eigen::Vector3d::UnitX(), 0.50, t), 25},       // same angle, other axis
      {PoseAt(z, 0.50, t + Eigen::Vector3d(0, 0, 50)), 15},  // 50 mm away
  };
  const std::vector<VotedPose> clusters = ClusterVotedPoses(poses, 10.0, 12 * kDeg);
  ASSERT_EQ(clusters.size(), 3u);
  EXPECT_DOUBLE_EQ(clusters[0].votes, 60);
  EXPECT_DOUBLE_EQ(clusters[1].votes, 25);
  EXPECT_DOUBLE_EQ(clusters[2].votes, 15);
  // Weighted mean of the three: angle (10*0.50 + 30*0.54 + 20*0.46) / 60, translation likewise.
  const Eigen::AngleAxisd mean(clusters[0].pose.rotation);
  EXPECT_NEAR(mean.angle(), (10 * 0.50 + 30 * 0.54 + 20 * 0.46) / 60, 1e-3);
  EXPECT_NEAR(std::abs(mean.axis().dot(z)), 1.0, 1e-9);
  EXPECT_NEAR((clusters[0].pose.translation - (t + Eigen::Vector3d(2, -4.0 / 3, 0))).norm(), 0,
              1e-9);
  EXPECT_NEAR(clusters[1].pose.rotation(1, 2), -std::sin(0.5), 1e-9);  // about x
  EXPECT_NEAR(clusters[2].pose.translation.z(), 850, 1e-9);
  EXPECT_TRUE(ClusterVotedPoses({}, 10.0, 0.2).empty());
}

TEST(Peers, EveryMethodReturnsPosesAndTheReportIsWritten) {
  const fs::path models = fs::path(CASCADE_SHARED_DATA_DIR) / "lmo" / "models";
  if (!fs::exists(models)) GTEST_SKIP() << "LM-O models not found at " << models;
  const fs::path root = fs::path(CASCADE_TEST_OUTPUT_DIR) / "peers";
  fs::remove_all(root);

  SynthOptions so = BenchScenePreset({1}, /*seed=*/3, /*boxes=*/1, /*cylinders=*/1,
                                     /*max_occlusion=*/0.1, {580, 640, 35, 60});
  so.models_dir = models;
  so.num_scenes = 1;
  so.frames_per_scene = 3;
  so.texture_contrast = 0.1;
  Synthesizer synth(so);
  ASSERT_EQ(synth.WriteDataset(root / "dataset"), 3);

  const std::vector<PeerFrame> frames = LoadPeerFrames(root / "dataset", {1}, 3);
  ASSERT_EQ(frames.size(), 3u);
  const std::vector<ObjectModel> loaded = LoadObjectModels(models, {1});

  PeerOptions o;
  ViewpointOptions& v = o.training.viewpoints;
  v.azimuth_step = v.elevation_step = v.inplane_step = 20 * kDeg;
  v.elevation_min = 20 * kDeg;
  v.elevation_max = 60 * kDeg;
  v.inplane_min = v.inplane_max = 0;
  o.pyramid.grid.latitude_min = 20 * kDeg;
  o.pyramid.grid.latitude_max = 70 * kDeg;
  o.pyramid.grid.latitude_step = 5 * kDeg;
  o.pyramid.grid.longitude_step = 10 * kDeg;
  o.pyramid.grid.radius_min = 560;
  o.pyramid.grid.radius_max = 680;
  o.pyramid.grid.radius_step = 60;
  o.linemod_threshold = 60;
  o.detector.min_score = 0.5;
  o.ppf_pixel_stride = 4;
  o.ppf_sampling_step = 0.1;  // training at 0.05 takes ~30 s per object
  o.ppf_drost_sampling_step = 0.1;

  std::vector<PeerRun> runs;
  for (PeerMethod m : AllPeerMethods()) {
    const long before = PeakRssKb();
    for (PeerRun& r : RunPeerMethod(m, loaded, frames, o)) {
      r.peak_rss_kb = PeakRssKb() - before;
      std::printf("%-16s setup %.1f s, %.0f ms/frame, %d poses, %d/%d correct\n", r.method.c_str(),
                  r.setup_s, r.MsPerFrame(), r.estimates, r.correct, r.targets);
      runs.push_back(r);
    }
  }
  std::set<std::string> names;
  for (const PeerRun& r : runs) {
    names.insert(r.method);
    EXPECT_EQ(r.frames, 3) << r.method;
    EXPECT_EQ(r.frame_ms.size(), 3u) << r.method;
    EXPECT_GT(r.targets, 0) << r.method;
    EXPECT_GE(r.estimates, 1) << r.method << " returned no pose";
    EXPECT_GT(r.MsPerFrame(), 0.0) << r.method;
    // The child-process protocol round-trips a run.
    const PeerRun back = ParsePeerRun(SerializePeerRun(r));
    EXPECT_EQ(back.method, r.method);
    EXPECT_EQ(back.correct, r.correct);
    EXPECT_EQ(back.frame_ms.size(), r.frame_ms.size());
  }
  EXPECT_EQ(names, (std::set<std::string>{"cascade", "cascade-pyramid", "linemod", "linemod+pso",
                                          "linemod-3z", "linemod-3z+pso", "ppf", "ppf-drost"}));

  WritePeerReport(root / "out", runs, "test");
  for (const char* file : {"peers.csv", "peers.md", "scaling.png"})
    EXPECT_GT(fs::file_size(root / "out" / file), 0u) << file;
  std::ifstream md(root / "out" / "peers.md");
  const std::string text((std::istreambuf_iterator<char>(md)), {});
  EXPECT_NE(text.find("| linemod+pso |"), std::string::npos);
  EXPECT_NE(text.find("x cv::linemod"), std::string::npos);
}

}  // namespace
}  // namespace cascade
