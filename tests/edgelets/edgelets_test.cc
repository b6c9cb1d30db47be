// The edgelet stage (Appendix B): edgelet sampling, the Hough index against the exhaustive
// stripe, the descriptor's similarity invariance, deterministic tracing, the codebook file, and
// detection of a rendered part at a pose between the training views, and the ape on real LM-O
// frames.
#include "edgelets/edgelets.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>

#include "core/errors.h"
#include "core/image_ops.h"
#include "io/io.h"
#include "render/render.h"
#include "synth/synth.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;

// Measured: 9 of the 17 instances (bench_edgelets' ape row: 47 % at 1 FPPI over all 40 frames).
constexpr int kApeBoxedAtLeast = 6;

fs::path OutDir(const std::string& name) {
  const fs::path dir = fs::path(CASCADE_TEST_OUTPUT_DIR) / "edgelets" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

OrientedEdges EdgesOf(const cv::Mat& bgr) {
  const OrientedDistance d =
      ComputeOrientedDistance(bgr, cv::Rect(0, 0, bgr.cols, bgr.rows), SceneEdgeOptions{}, 10);
  return {d.edges, d.orientation};
}

TEST(Edgelets, SampledAlongTheSidesOfASquare) {
  cv::Mat image(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::rectangle(image, cv::Rect(80, 60, 160, 120), cv::Scalar(255, 255, 255), cv::FILLED);
  const std::vector<Edgelet> e = SampleEdgelets(EdgesOf(image), 8, 0.6, 1.0, 1000);
  // About one edgelet per 8 px of the 560 px perimeter (the corners give none).
  EXPECT_GE(e.size(), 40u);
  EXPECT_LE(e.size(), 140u);
  int straight = 0;
  for (const Edgelet& x : e) {
    const double a = x.angle;
    const bool horizontal = std::min(a, M_PI - a) < 0.1;
    const bool vertical = std::abs(a - M_PI / 2) < 0.1;
    // Along a side, within 1.5 px of it (the rounded corners give a few others).
    const bool on_side =
        (horizontal && (std::abs(x.mid.y - 60) < 1.5 || std::abs(x.mid.y - 179) < 1.5)) ||
        (vertical && (std::abs(x.mid.x - 80) < 1.5 || std::abs(x.mid.x - 239) < 1.5));
    straight += on_side;
  }
  EXPECT_GE(straight, 0.9 * e.size());
}

TEST(HoughIndex, StripesEqualTheExhaustiveSearch) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(0, 639), uy(0, 479), ua(0, static_cast<float>(M_PI));
  std::vector<Edgelet> e(1500);
  for (Edgelet& x : e) x = {{ux(rng), uy(rng)}, ua(rng)};
  const HoughIndex index(e, cv::Size(640, 480), 0.5 * M_PI / 180, 2.0);
  std::uniform_real_distribution<double> dir(-M_PI, M_PI);
  long long found = 0;
  for (int q = 0; q < 300; ++q) {
    const cv::Point2f from = e[q].mid;
    const double d = dir(rng);
    std::vector<std::pair<float, int>> a, b;
    index.Stripe(from, d, 9, 10, 300, &a);
    StripeExhaustive(e, from, d, 9, 10, 300, &b);
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    ASSERT_EQ(a, b) << "query " << q;
    found += static_cast<long long>(a.size());
  }
  EXPECT_GT(found, 300);  // the stripes are not all empty
}

std::vector<Edgelet> Transform(const std::vector<Edgelet>& e, double angle, double s,
                               cv::Point2f t) {
  std::vector<Edgelet> out;
  for (const Edgelet& x : e) {
    Edgelet y;
    y.mid = cv::Point2f(
                static_cast<float>(s * (std::cos(angle) * x.mid.x - std::sin(angle) * x.mid.y)),
                static_cast<float>(s * (std::sin(angle) * x.mid.x + std::cos(angle) * x.mid.y))) +
            t;
    double a = std::fmod(x.angle + angle, M_PI);
    if (a < 0) a += M_PI;
    y.angle = static_cast<float>(a);
    out.push_back(y);
  }
  return out;
}

TEST(Constellations, TracedAndDescribedInvariantlyUnderASimilarity) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-100, 100), ua(0, static_cast<float>(M_PI));
  std::vector<Edgelet> e(200);
  for (Edgelet& x : e) x = {{u(rng), u(rng)}, ua(rng)};
  TracingOptions tracing;
  const auto a = Transform(e, 0.0, 1.0, {320, 240});
  const auto b = Transform(e, 0.7, 1.3, {300, 250});
  const std::vector<Constellation> ca =
      TraceConstellations(a, cv::Size(640, 480), 2.0, tracing, true, 0);
  ASSERT_GT(ca.size(), 100u);
  // The same paths exist in the turned and scaled copy (stripes scale with it) and give the same
  // keys, but for quantisation at bin borders.
  TracingOptions scaled = tracing;
  const std::vector<Constellation> cb =
      TraceConstellations(b, cv::Size(640, 480), 2.6, scaled, true, 0);
  std::set<std::vector<int>> sa, sb;
  for (const Constellation& c : ca) sa.insert({c.index.begin(), c.index.begin() + c.size});
  for (const Constellation& c : cb) sb.insert({c.index.begin(), c.index.begin() + c.size});
  int common = 0;
  for (const auto& s : sa) common += sb.count(s);
  EXPECT_GT(common, 0.9 * sa.size());
  DescriptorOptions descriptor;
  int same = 0;
  for (const Constellation& c : ca)
    same += ConstellationKey(a, c, descriptor) == ConstellationKey(b, c, descriptor);
  EXPECT_GT(same, 0.8 * ca.size());
  // Detection traces are random but seeded.
  const auto d1 = TraceConstellations(a, cv::Size(640, 480), 2.0, tracing, false, 3);
  const auto d2 = TraceConstellations(a, cv::Size(640, 480), 2.0, tracing, false, 3);
  ASSERT_EQ(d1.size(), d2.size());
  for (size_t k = 0; k < d1.size(); ++k) EXPECT_EQ(d1[k].index, d2[k].index);
}

TEST(TrainingOptions, BadValuesAreRefused) {
  EdgeletTrainOptions o;
  o.tracing.path = {0.5};
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.tracing.min_distance = 200;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.views.inplane_max = 1.0;
  EXPECT_THROW(o.Check(), InputError);
  EdgeletDetectOptions d;
  d.min_score = 2;
  EXPECT_THROW(d.Check(), InputError);
}

// Two embedded parts, a coarse sphere (for the test's time).
const EdgeletCodebook& SmallCodebook() {
  static const EdgeletCodebook book = [] {
    std::vector<ObjectModel> parts = DefaultParts();
    std::vector<ObjectModel> two = {parts[0], parts[4]};
    EdgeletTrainOptions o;
    o.views.view_step = 20.0 * M_PI / 180;
    return TrainEdgeletCodebook(two, Camera::KinectV1(), o);
  }();
  return book;
}

TEST(Codebook, RoundTripAndDamageRefused) {
  const EdgeletCodebook& book = SmallCodebook();
  ASSERT_EQ(book.objects.size(), 2u);
  EXPECT_GT(book.entries.size(), 1000u);
  const fs::path dir = OutDir("codebook");
  const fs::path path = dir / "book.edgelets";
  WriteEdgeletCodebook(path, book);
  const EdgeletCodebook back = ReadEdgeletCodebook(path);
  EXPECT_EQ(back.keys, book.keys);
  EXPECT_EQ(back.offsets, book.offsets);
  ASSERT_EQ(back.entries.size(), book.entries.size());
  EXPECT_EQ(0, std::memcmp(back.entries.data(), book.entries.data(),
                           book.entries.size() * sizeof(CodebookEntry)));
  EXPECT_EQ(back.objects[1].views.size(), book.objects[1].views.size());
  EXPECT_EQ(back.options.tracing.path, book.options.tracing.path);
  // A flipped byte and a truncated file are refused, naming the file.
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (const std::string& bad : {bytes.substr(0, bytes.size() / 2), [&] {
                                   std::string b = bytes;
                                   b[b.size() / 2] ^= 0x5a;
                                   return b;
                                 }()}) {
    const fs::path p = dir / "bad.edgelets";
    std::ofstream(p, std::ios::binary) << bad;
    try {
      ReadEdgeletCodebook(p);
      FAIL() << "damaged codebook read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("bad.edgelets"), std::string::npos) << e.what();
    }
  }
}

TEST(Detect, FindsAPartTurnedBetweenTrainingViews) {
  const EdgeletCodebook& book = SmallCodebook();
  std::vector<ObjectModel> parts = DefaultParts();
  Renderer renderer;
  const int model = renderer.AddModel(parts[4]);
  const Camera camera = Camera::KinectV1();
  // A view 7 deg off the nearest sampled direction, turned 40 deg in-plane, 1.25x nearer.
  const EdgeletObject& object = book.objects[1];
  const Eigen::Matrix3d view = object.views[7].rotation;
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                            Eigen::AngleAxisd(0.12, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                            view;
  const Rigid3d pose(r, Eigen::Vector3d(40, -20, object.views[7].distance / 1.25));
  // The part over a smooth, noisy grey background (the paper's images hold mild clutter).
  RenderOptions shaded;
  shaded.outputs = kRenderColor | kRenderMask;
  shaded.light_direction_cam = Eigen::Vector3d(0.3, -0.4, -1).normalized();
  const Rendering rendering = renderer.Render(model, pose, camera, {}, shaded);
  cv::Mat bgr(camera.height, camera.width, CV_8UC3);
  cv::randn(bgr, cv::Scalar(70, 80, 90), cv::Scalar(6, 6, 6));
  cv::GaussianBlur(bgr, bgr, cv::Size(0, 0), 1.0);
  rendering.color.copyTo(bgr, rendering.mask);
  EdgeletDetectOptions options;
  options.min_score = 0.3;
  EdgeletSummary summary;
  const std::vector<EdgeletDetection> found = DetectEdgelets(book, bgr, camera, options, &summary);
  RenderOptions ro;
  ro.outputs = kRenderMask;
  const cv::Rect truth = cv::boundingRect(renderer.Render(model, pose, camera, {}, ro).mask);
  cv::Mat overlay = bgr.clone();
  cv::rectangle(overlay, truth, cv::Scalar(255, 255, 255), 1);
  for (const auto& d : found) cv::rectangle(overlay, d.bbox, cv::Scalar(0, 255, 0), 2);
  cv::imwrite((OutDir("detect") / "overlay.png").string(), overlay);
  ASSERT_FALSE(found.empty()) << summary.edgelets << " edgelets, " << summary.matches
                              << " matches, " << summary.clusters << " clusters";
  // The same output for any thread count (the votes are summed in fixed point).
  {
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const std::vector<EdgeletDetection> one = DetectEdgelets(book, bgr, camera, options);
    omp_set_num_threads(threads);
    ASSERT_EQ(one.size(), found.size());
    for (size_t k = 0; k < one.size(); ++k) {
      EXPECT_EQ(one[k].obj_id, found[k].obj_id);
      EXPECT_EQ(one[k].score, found[k].score);
      EXPECT_EQ(one[k].bbox, found[k].bbox);
    }
  }
  // The part is among the three best, boxed (a view up to 7.5 deg off the part's holds about half
  // of its edge points within the tolerance, so the score stays moderate).
  const EdgeletDetection* hit = nullptr;
  for (size_t k = 0; k < found.size() && k < 3 && !hit; ++k)
    if (found[k].obj_id == parts[4].id && BoxIoU(found[k].bbox, truth) > 0.5) hit = &found[k];
  ASSERT_NE(hit, nullptr) << "best: obj " << found[0].obj_id << " " << found[0].bbox << " vs "
                          << truth;
  EXPECT_NEAR(hit->scale, 1.25, 0.25);
  // The coarse pose: at the true distance (the tube's views look alike under turns, so the
  // rotation is not checked).
  EXPECT_NEAR(hit->cam_from_model.translation.norm(), pose.translation.norm(),
              0.25 * pose.translation.norm());
}

// Real LM-O RGB frames: the ape (obj 1) alone in the codebook; its instances at least half visible
// in the first 20 frames, and how many of them the best-scoring ape detection of the frame boxes.
TEST(Detect, FindsTheApeOnRealLmoFrames) {
  const fs::path root = fs::path(CASCADE_SHARED_DATA_DIR) / "lmo";
  if (!fs::exists(root / "test")) GTEST_SKIP() << "no LM-O data under " << root;
  const BopDataset data(root);
  const std::vector<ObjectModel> ape = LoadObjectModels(root / "models", {1});
  const EdgeletCodebook book =
      TrainEdgeletCodebook(ape, ReadCameraJson(root / "camera.json"), EdgeletTrainOptions{});
  EdgeletDetectOptions options;
  options.min_score = 0.2;
  int instances = 0, boxed = 0;
  for (int scene_id : data.SceneIds()) {
    const SceneData scene = data.ReadScene(scene_id);
    int frames = 0;
    for (const auto& [im_id, gt] : scene.gt) {
      if (++frames > 20) break;
      const auto& info = scene.gt_info.at(im_id);
      cv::Rect truth;
      for (size_t k = 0; k < gt.size(); ++k)
        if (gt[k].obj_id == 1 && info[k].visib_fract >= 0.5) truth = info[k].bbox_visib;
      if (truth.empty()) continue;
      ++instances;
      const RgbdFrame frame = data.LoadFrame(scene_id, im_id, scene);
      const auto found = DetectEdgelets(book, frame.rgb, frame.camera, options);
      if (!found.empty() && BoxIoU(found[0].bbox, truth) >= 0.5) ++boxed;
    }
  }
  ASSERT_GT(instances, 10);
  std::printf("ape boxed first in %d of %d frames\n", boxed, instances);
  EXPECT_GE(boxed, kApeBoxedAtLeast) << "of " << instances;
}

}  // namespace
}  // namespace cascade
