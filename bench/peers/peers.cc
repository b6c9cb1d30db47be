#include "peers/peers.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd/linemod.hpp>
#include <opencv2/surface_matching.hpp>
#include <opencv2/surface_matching/ppf_helpers.hpp>
#include <optional>
#include <random>
#include <sstream>

#include "core/errors.h"
#include "core/progress.h"
#include "eval/eval.h"
#include "render/render.h"

namespace cascade {

namespace fs = std::filesystem;

namespace {

std::string IdList(const std::vector<int>& ids, char sep = '_') {
  std::string s;
  for (size_t i = 0; i < ids.size(); ++i)
    s += (i ? std::string(1, sep) : "") + std::to_string(ids[i]);
  return s;
}

std::vector<int> ModelIds(const std::vector<ObjectModel>& models) {
  std::vector<int> ids;
  for (const ObjectModel& m : models) ids.push_back(m.id);
  return ids;
}

// Scores the estimates of every frame with the project's evaluation (no VSD).
void Score(const std::vector<PeerFrame>& frames,
           const std::vector<std::vector<PoseEstimate>>& estimates,
           const std::vector<ObjectModel>& loaded, double km, PeerRun* run) {
  EvalOptions eo;
  eo.compute_vsd = false;
  eo.km = {km};
  eo.km_highlight = km;
  const EvalModelSet models(loaded, eo);
  std::vector<TargetRecord> records;
  const std::vector<int> ids = ModelIds(loaded);
  for (size_t f = 0; f < frames.size(); ++f) {
    std::vector<Target> targets;
    for (const Target& t : frames[f].targets)
      if (std::find(ids.begin(), ids.end(), t.obj_id) != ids.end()) targets.push_back(t);
    const ImageEvaluation ev = EvaluateImage(targets, frames[f].gt, frames[f].gt_info, estimates[f],
                                             cv::Mat(), frames[f].frame.camera, models, eo);
    records.insert(records.end(), ev.targets.begin(), ev.targets.end());
    run->estimates += static_cast<int>(estimates[f].size());
  }
  const RecognitionTable table = ComputeRecognition(records, {km});
  run->frames = static_cast<int>(frames.size());
  run->targets = table.pooled.targets;
  run->correct = table.pooled.correct.empty() ? 0 : table.pooled.correct[0];
  run->pooled = table.pooled.rate.empty() ? 0.0 : table.pooled.rate[0];
  run->rate = table.average.empty() ? 0.0 : table.average[0];
}

PoseEstimate MakeEstimate(const PeerFrame& f, int obj_id, double score, const Rigid3d& pose) {
  PoseEstimate e;
  e.scene_id = f.scene_id;
  e.im_id = f.im_id;
  e.obj_id = obj_id;
  e.score = score;
  e.cam_from_model = pose;
  return e;
}

// ---------------------------------------------------------------------------------------
// The cascade (hashing or pyramid candidates, PSO).

std::vector<PeerRun> RunCascade(bool pyramid, const std::vector<ObjectModel>& loaded,
                                const std::vector<PeerFrame>& frames, const PeerOptions& options) {
  const Camera camera = frames.empty() ? Camera::KinectV1() : frames[0].frame.camera;
  Timer setup;
  std::shared_ptr<TemplateDb> db;
  const fs::path db_path = options.cache.empty()
                               ? fs::path()
                               : options.cache / ("peers_" + options.cache_tag + "_" +
                                                  IdList(ModelIds(loaded)) + ".tdb");
  if (!db_path.empty() && fs::exists(db_path)) {
    // A cached DB of another format version or other training options is retrained.
    try {
      db = std::make_shared<TemplateDb>(LoadTemplateDb(db_path));
      if (!TrainedWith(*db, options.training, options.hashing)) db.reset();
    } catch (const InputError&) {
      db.reset();
    }
  }
  if (!db) {
    db = std::make_shared<TemplateDb>(
        TrainTemplateDb(loaded, camera, options.training, options.hashing));
    if (!db_path.empty()) {
      fs::create_directories(db_path.parent_path());
      SaveTemplateDb(db_path, *db);
    }
  }
  DetectorOptions o = options.detector;
  o.objects = ModelIds(loaded);
  o.refine = RefineMode::kPso;
  o.pso = options.pso;
  o.candidates = pyramid ? CandidateSource::kPyramid : CandidateSource::kHashing;
  Detector detector(db, loaded, o);
  if (pyramid) {
    const PoseGridOptions& g = options.pyramid.grid;
    std::ostringstream tag;
    tag << "peers_" << options.cache_tag << "_pyr_r" << g.radius_min << "-" << g.radius_max << "-"
        << g.radius_step;
    if (g.inplane_max > g.inplane_min)
      tag << "_ip" << std::lround(g.inplane_min * 180 / M_PI) << "-"
          << std::lround(g.inplane_max * 180 / M_PI) << "-"
          << std::lround(g.inplane_step * 180 / M_PI);
    std::vector<std::shared_ptr<const TemplatePyramid>> pyramids;
    Renderer renderer;
    for (const ObjectModel& m : loaded) {
      const fs::path path = options.cache.empty() ? fs::path()
                                                  : options.cache / tag.str() /
                                                        ("obj_" + std::to_string(m.id) + ".pyr");
      if (!path.empty() && fs::exists(path)) {
        pyramids.push_back(std::make_shared<const TemplatePyramid>(LoadTemplatePyramid(path)));
        continue;
      }
      const int index = renderer.AddModel(m);
      auto p = std::make_shared<const TemplatePyramid>(
          BuildTemplatePyramid(m, renderer, index, camera, options.pyramid));
      if (!path.empty()) {
        fs::create_directories(path.parent_path());
        SaveTemplatePyramid(path, *p);
      }
      pyramids.push_back(std::move(p));
    }
    detector.SetPyramids(pyramids);
  }
  PeerRun run;
  run.method = ToString(pyramid ? PeerMethod::kCascadePyramid : PeerMethod::kCascadeHashing);
  run.loaded = ModelIds(loaded);
  run.setup_s = setup.ElapsedMs() / 1000;
  std::vector<std::vector<PoseEstimate>> estimates(frames.size());
  ProgressBar bar(run.method, frames.size(), options.progress);
  for (size_t f = 0; f < frames.size(); ++f) {
    Timer timer;
    const DetectionOutput out = detector.Detect(frames[f].frame);
    for (const Detection& d : out.detections)
      estimates[f].push_back(MakeEstimate(frames[f], d.obj_id, d.score, d.cam_from_model));
    run.frame_ms.push_back(timer.ElapsedMs());
    bar.Advance();
  }
  bar.Finish();
  Score(frames, estimates, loaded, options.km, &run);
  return {run};
}

// ---------------------------------------------------------------------------------------
// cv::linemod

// What the bench keeps per LINEMOD template to turn a match into a pose.
struct LinemodView {
  Eigen::Matrix3d rotation;      // template cam_from_model rotation
  Eigen::Vector3d model_center;  // model point on the optical axis at z_t (bounding-box centre)
  double z_t = 0.0;
  cv::Point2d center_offset;            // projected centre relative to the match position (px)
  std::vector<cv::Point> depth_points;  // depth-modality features relative to the match position
  std::vector<float> depth_values;      // template depth at them, mm
};

cv::Mat DepthU16(const cv::Mat& depth_mm) {
  cv::Mat out;
  depth_mm.convertTo(out, CV_16U, 1.0, 0.5);  // saturates negatives to 0
  return out;
}

// The camera distances the frames' ground truth spans, for the loaded objects (min, max, mm);
// {0, 0} without ground truth.
std::pair<double, double> FrameDistances(const std::vector<PeerFrame>& frames,
                                         const std::vector<ObjectModel>& loaded) {
  double lo = 0, hi = 0;
  for (const PeerFrame& f : frames)
    for (const GtInstance& g : f.gt) {
      if (std::none_of(loaded.begin(), loaded.end(),
                       [&](const ObjectModel& m) { return m.id == g.obj_id; }))
        continue;
      const double z = g.cam_from_model.translation.norm();
      lo = lo > 0 ? std::min(lo, z) : z;
      hi = std::max(hi, z);
    }
  return {lo, hi};
}

// `three_distances`: every view also at the nearest and farthest distance of the frames (their
// ground truth's range), as LINEMOD's users train it; else at the cascade's Z_t alone.
std::vector<PeerRun> RunLinemod(const std::vector<ObjectModel>& loaded,
                                const std::vector<PeerFrame>& frames, const PeerOptions& options,
                                bool three_distances) {
  const Camera camera = frames.empty() ? Camera::KinectV1() : frames[0].frame.camera;
  Timer setup;
  cv::Ptr<cv::linemod::Detector> lm = cv::linemod::getDefaultLINEMOD();
  Renderer renderer;
  std::vector<int> render_index;
  std::map<std::string, std::vector<LinemodView>> views_of;
  std::map<std::string, int> obj_of;
  std::vector<std::string> class_ids;
  const std::vector<Viewpoint> views = SampleViewpoints(options.training.viewpoints);
  const auto [near_z, far_z] = FrameDistances(frames, loaded);
  RenderOptions ro;
  ro.outputs = kRenderDepth | kRenderMask | kRenderColor;
  for (const ObjectModel& m : loaded) {
    render_index.push_back(renderer.AddModel(m));
    const std::string class_id = "obj_" + std::to_string(m.id);
    class_ids.push_back(class_id);
    obj_of[class_id] = m.id;
    // The cascade's training distance: the object fills the 108 px template in every view.
    const double z_0 = TrainingDistance(m, camera, options.training.template_size, views);
    std::vector<double> distances = {z_0};
    if (three_distances && near_z > 0) distances = {near_z, std::sqrt(near_z * far_z), far_z};
    std::vector<LinemodView>& infos = views_of[class_id];
    for (const double z_t : distances)
      for (size_t begin = 0; begin < views.size(); begin += 256) {
        // The crop holds the object at this distance (it fills template_size px at Z_t).
        const int size = static_cast<int>(std::ceil(options.training.template_size * z_0 / z_t)) +
                         2 * options.linemod_render_border;
        const Camera crop(camera.fx(), camera.fy(), (size - 1) / 2.0, (size - 1) / 2.0, size, size);
        const size_t end = std::min(views.size(), begin + 256);
        std::vector<Rigid3d> poses;
        for (size_t i = begin; i < end; ++i) poses.push_back(TemplatePose(m, views[i], z_t));
        const std::vector<Rendering> r =
            renderer.RenderBatch(render_index.back(), poses, crop, RenderRegion::Full(), ro);
        for (size_t i = 0; i < r.size(); ++i) {
          cv::Rect box;
          const int id =
              lm->addTemplate({r[i].color, DepthU16(r[i].depth)}, class_id, r[i].mask, &box);
          if (id < 0) continue;
          if (static_cast<int>(infos.size()) <= id) infos.resize(id + 1);
          LinemodView& v = infos[id];
          v.rotation = poses[i].rotation;
          v.z_t = z_t;
          v.model_center = poses[i].Inverse() * Eigen::Vector3d(0, 0, z_t);
          v.center_offset = {crop.cx() - box.x, crop.cy() - box.y};
          for (const cv::linemod::Template& t : lm->getTemplates(class_id, id)) {
            if (t.pyramid_level != 0 || t.features.empty()) continue;
            // Modality 1 (depth normals) is the second level-0 template.
            if (&t != &lm->getTemplates(class_id, id)[1]) continue;
            for (const cv::linemod::Feature& f : t.features) {
              const float d = r[i].depth.at<float>(box.y + f.y, box.x + f.x);
              if (d <= 0) continue;
              v.depth_points.emplace_back(f.x, f.y);
              v.depth_values.push_back(d);
            }
          }
        }
      }
  }
  PeerRun plain, refined;
  plain.method = three_distances ? "linemod-3z" : "linemod";
  refined.method = plain.method + "+pso";
  plain.loaded = refined.loaded = ModelIds(loaded);
  plain.setup_s = refined.setup_s = setup.ElapsedMs() / 1000;
  std::vector<std::vector<PoseEstimate>> est_plain(frames.size()), est_refined(frames.size());
  ProgressBar bar(plain.method, frames.size(), options.progress);
  for (size_t f = 0; f < frames.size(); ++f) {
    const RgbdFrame& frame = frames[f].frame;
    Timer timer;
    const cv::Mat depth16 = DepthU16(frame.depth);
    std::vector<cv::linemod::Match> matches;
    lm->match({frame.rgb, depth16}, options.linemod_threshold, matches, class_ids);
    std::map<std::string, bool> done;
    struct Found {
      int model;
      double score;
      Rigid3d pose;
    };
    std::vector<Found> found;
    for (const cv::linemod::Match& match : matches) {  // best first
      if (done[match.class_id]) continue;
      done[match.class_id] = true;
      const LinemodView& v = views_of[match.class_id][match.template_id];
      // Depth of the centre: the scene depth minus the template's at its depth features.
      std::vector<float> diffs;
      for (size_t k = 0; k < v.depth_points.size(); ++k) {
        const int x = match.x + v.depth_points[k].x, y = match.y + v.depth_points[k].y;
        if (x < 0 || y < 0 || x >= frame.depth.cols || y >= frame.depth.rows) continue;
        const float d = frame.depth.at<float>(y, x);
        if (d > 0) diffs.push_back(d - v.depth_values[k]);
      }
      double z = v.z_t;
      if (!diffs.empty()) {
        std::nth_element(diffs.begin(), diffs.begin() + diffs.size() / 2, diffs.end());
        z += diffs[diffs.size() / 2];
      }
      // As InitialPose: the template rotation turned onto the ray of the matched centre.
      const Eigen::Vector3d center =
          camera.Backproject(match.x + v.center_offset.x, match.y + v.center_offset.y, z);
      const Eigen::Matrix3d ray_from_axis =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), center.normalized())
              .toRotationMatrix();
      Rigid3d pose;
      pose.rotation = ray_from_axis * v.rotation;
      pose.translation = center - pose.rotation * v.model_center;
      const int obj = obj_of[match.class_id];
      const int model = static_cast<int>(std::find(plain.loaded.begin(), plain.loaded.end(), obj) -
                                         plain.loaded.begin());
      found.push_back({model, match.similarity / 100.0, pose});
      est_plain[f].push_back(MakeEstimate(frames[f], obj, match.similarity / 100.0, pose));
    }
    const double match_ms = timer.ElapsedMs();
    plain.frame_ms.push_back(match_ms);
    Timer pso_timer;
    if (!found.empty()) {
      const RefineScene scene = PrepareRefineScene(frame, options.pso);
      for (const Found& x : found) {
        const RefineResult r = RefinePose(scene, renderer, render_index[x.model], loaded[x.model],
                                          x.pose, options.pso);
        est_refined[f].push_back(
            MakeEstimate(frames[f], loaded[x.model].id, x.score, r.cam_from_model));
      }
    }
    refined.frame_ms.push_back(match_ms + pso_timer.ElapsedMs());
    bar.Advance();
  }
  bar.Finish();
  Score(frames, est_plain, loaded, options.km, &plain);
  Score(frames, est_refined, loaded, options.km, &refined);
  return {plain, refined};
}

// ---------------------------------------------------------------------------------------
// cv::ppf_match_3d

Rigid3d FromMatx(const cv::Matx44d& m) {
  Rigid3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.rotation(i, j) = m(i, j);
    r.translation[i] = m(i, 3);
  }
  return r;
}

cv::Matx44d ToMatx(const Rigid3d& pose) {
  cv::Matx44d m = cv::Matx44d::eye();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m(i, j) = pose.rotation(i, j);
    m(i, 3) = pose.translation[i];
  }
  return m;
}

// The dominant plane of a cloud by RANSAC (seeded): the indices of the points off it, all of them
// when no plane holds at least min_fraction of the points within `threshold` mm.
std::vector<int> OffDominantPlane(const std::vector<Eigen::Vector3d>& points, double threshold,
                                  double min_fraction, int iterations) {
  std::vector<int> all(points.size());
  for (size_t i = 0; i < points.size(); ++i) all[i] = static_cast<int>(i);
  if (points.size() < 3) return all;
  std::mt19937 rng(1);
  std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
  double best_d = 0;
  size_t best_count = 0;
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Vector3d& a = points[pick(rng)];
    const Eigen::Vector3d& b = points[pick(rng)];
    const Eigen::Vector3d& c = points[pick(rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-6) continue;
    n.normalize();
    const double d = -n.dot(a);
    size_t count = 0;
    for (const Eigen::Vector3d& p : points) count += std::abs(n.dot(p) + d) <= threshold;
    if (count > best_count) best_count = count, best_n = n, best_d = d;
  }
  if (best_count < min_fraction * points.size()) return all;
  std::vector<int> off;
  for (size_t i = 0; i < points.size(); ++i)
    if (std::abs(best_n.dot(points[i]) + best_d) > threshold) off.push_back(static_cast<int>(i));
  return off;
}

// `drost`: Drost et al.'s model sampling (0.05 d) and the scene's dominant plane (the table)
// removed before matching; else the bench's faster sampling on the whole scene.
std::vector<PeerRun> RunPpf(const std::vector<ObjectModel>& loaded,
                            const std::vector<PeerFrame>& frames, const PeerOptions& options,
                            bool drost) {
  namespace ppf = cv::ppf_match_3d;
  const double sampling_step = drost ? options.ppf_drost_sampling_step : options.ppf_sampling_step;
  Timer setup;
  std::vector<std::unique_ptr<ppf::PPF3DDetector>> detectors;
  std::vector<cv::Mat> model_clouds;
  for (const ObjectModel& m : loaded) {
    Mesh mesh = m.mesh;
    if (!mesh.HasNormals()) mesh.ComputeVertexNormals();
    cv::Mat pc(static_cast<int>(mesh.vertices.size()), 6, CV_32F);
    for (int i = 0; i < pc.rows; ++i)
      for (int k = 0; k < 3; ++k) {
        pc.at<float>(i, k) = mesh.vertices[i][k];
        pc.at<float>(i, 3 + k) = mesh.normals[i][k];
      }
    auto d = std::make_unique<ppf::PPF3DDetector>(sampling_step, options.ppf_distance_step);
    // OpenCV's own pose clustering is switched off (threshold 0: every vote's pose stays a
    // cluster of its own) and done by ClusterVotedPoses: its defaults are not usable (the
    // position threshold is the relative sampling step read as millimetres, 0.07 mm, and the
    // rotation threshold 360 / angle_step read as radians, 30 rad), and it compares rotations
    // by their angles alone, whatever their axes.
    d->setSearchParams(0.0, 0.0, false);
    d->trainModel(pc);
    detectors.push_back(std::move(d));
    // ICP registers a subsampled model cloud (every k-th vertex, at most ~3,000).
    const int stride = std::max(1, pc.rows / 3000);
    cv::Mat sub;
    for (int i = 0; i < pc.rows; i += stride) sub.push_back(pc.row(i));
    model_clouds.push_back(sub);
  }
  PeerRun run;
  run.method = ToString(drost ? PeerMethod::kPpfDrost : PeerMethod::kPpf);
  run.loaded = ModelIds(loaded);
  run.setup_s = setup.ElapsedMs() / 1000;
  std::vector<std::vector<PoseEstimate>> estimates(frames.size());
  ProgressBar bar(run.method, frames.size(), options.progress);
  for (size_t f = 0; f < frames.size(); ++f) {
    const RgbdFrame& frame = frames[f].frame;
    Timer timer;
    std::vector<Eigen::Vector3d> cloud;
    const int s = std::max(1, options.ppf_pixel_stride);
    for (int y = 0; y < frame.depth.rows; y += s)
      for (int x = 0; x < frame.depth.cols; x += s) {
        const float z = frame.depth.at<float>(y, x);
        if (z > 0) cloud.push_back(frame.camera.Backproject(x, y, z));
      }
    std::vector<int> keep(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) keep[i] = static_cast<int>(i);
    if (drost) keep = OffDominantPlane(cloud, options.ppf_plane_threshold, 0.2, 300);
    cv::Mat points(static_cast<int>(keep.size()), 3, CV_32F);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
    for (size_t i = 0; i < keep.size(); ++i) {
      for (int k = 0; k < 3; ++k) points.at<float>(static_cast<int>(i), k) = cloud[keep[i]][k];
      lo = lo.cwiseMin(cloud[keep[i]]);
      hi = hi.cwiseMax(cloud[keep[i]]);
    }
    const double scene_diagonal = keep.empty() ? 0.0 : (hi - lo).norm();
    if (points.rows >= 10) {
      cv::Mat scene;
      ppf::computeNormalsPC3d(points, scene, options.ppf_normal_neighbours, true,
                              cv::Vec3f(0, 0, 0));
      // The loaded objects' detectors are independent: one per thread (OpenCV's matcher runs
      // on one core in Debian's build).
      std::vector<std::optional<PoseEstimate>> found(detectors.size());
#pragma omp parallel for schedule(dynamic, 1)
      for (int k = 0; k < static_cast<int>(detectors.size()); ++k) {
        try {
          std::vector<ppf::Pose3DPtr> results;
          // OpenCV samples the scene relative to its bounding box; Drost et al. sample it as the
          // model (sampling step x the object's diameter).
          const double scene_distance =
              drost ? sampling_step * loaded[k].diameter / std::max(1.0, scene_diagonal)
                    : options.ppf_scene_distance;
          detectors[k]->match(scene, results, options.ppf_scene_sample_step, scene_distance);
          std::vector<VotedPose> voted;
          for (const ppf::Pose3DPtr& p : results)
            voted.push_back({FromMatx(p->pose), static_cast<double>(p->numVotes)});
          voted =
              ClusterVotedPoses(std::move(voted), options.ppf_cluster_position * loaded[k].diameter,
                                options.ppf_cluster_rotation);
          results.clear();
          for (const VotedPose& v : voted) {
            if (static_cast<int>(results.size()) >= std::max(1, options.ppf_icp_poses)) break;
            cv::Matx44d m = ToMatx(v.pose);
            auto pose = cv::makePtr<ppf::Pose3D>(0.0, 0, static_cast<size_t>(v.votes));
            pose->updatePose(m);
            results.push_back(pose);
          }
          if (results.empty()) continue;
          ppf::ICP icp(options.ppf_icp_iterations, 0.005f, 2.5f, 8);
          icp.registerModelToScene(model_clouds[k], scene, results);
          const ppf::Pose3DPtr best = *std::min_element(
              results.begin(), results.end(), [](const ppf::Pose3DPtr& a, const ppf::Pose3DPtr& b) {
                return a->residual < b->residual;
              });
          found[k] = MakeEstimate(frames[f], loaded[k].id, static_cast<double>(best->numVotes),
                                  FromMatx(best->pose));
        } catch (const cv::Exception& e) {
          // OpenCV's matcher asserts on some clouds (an empty sampled scene for FLANN): no
          // pose for this object in this frame.
#pragma omp critical
          std::fprintf(stderr, "ppf: frame %d, object %d: %s\n", frames[f].im_id, loaded[k].id,
                       e.what());
        }
      }
      for (const auto& e : found)
        if (e) estimates[f].push_back(*e);
    }
    run.frame_ms.push_back(timer.ElapsedMs());
    bar.Advance();
  }
  bar.Finish();
  Score(frames, estimates, loaded, options.km, &run);
  return {run};
}

}  // namespace

// ---------------------------------------------------------------------------------------

std::vector<VotedPose> ClusterVotedPoses(std::vector<VotedPose> poses, double max_translation,
                                         double max_angle) {
  std::stable_sort(poses.begin(), poses.end(),
                   [](const VotedPose& a, const VotedPose& b) { return a.votes > b.votes; });
  struct Cluster {
    Rigid3d first;
    Eigen::Quaterniond q_first;
    Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
    Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
    double weight = 0;
    double votes = 0;
  };
  std::vector<Cluster> clusters;
  for (const VotedPose& p : poses) {
    Cluster* home = nullptr;
    for (Cluster& c : clusters) {
      if ((p.pose.translation - c.first.translation).norm() >= max_translation) continue;
      const Eigen::AngleAxisd delta(c.first.rotation.transpose() * p.pose.rotation);
      if (std::abs(delta.angle()) >= max_angle) continue;
      home = &c;
      break;
    }
    if (home == nullptr) {
      clusters.emplace_back();
      home = &clusters.back();
      home->first = p.pose;
      home->q_first = Eigen::Quaterniond(p.pose.rotation);
    }
    Eigen::Quaterniond q(p.pose.rotation);
    if (q.dot(home->q_first) < 0) q.coeffs() *= -1;
    const double w = std::max(1.0, p.votes);
    home->q_sum += w * q.coeffs();
    home->t_sum += w * p.pose.translation;
    home->weight += w;
    home->votes += p.votes;
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const Cluster& a, const Cluster& b) { return a.votes > b.votes; });
  std::vector<VotedPose> out;
  for (const Cluster& c : clusters) {
    Eigen::Quaterniond q;
    q.coeffs() = c.q_sum.normalized();
    VotedPose v;
    v.pose.rotation = q.toRotationMatrix();
    v.pose.translation = c.t_sum / c.weight;
    v.votes = c.votes;
    out.push_back(v);
  }
  return out;
}

double PeerRun::MsPerFrame() const {
  return frame_ms.empty()
             ? 0.0
             : std::accumulate(frame_ms.begin(), frame_ms.end(), 0.0) / frame_ms.size();
}

std::vector<PeerFrame> LoadPeerFrames(const fs::path& dataset, const std::vector<int>& objects,
                                      int max_frames, const std::string& split) {
  const BopDataset bop(dataset, split);
  const std::vector<Target> all = bop.ReadTargets();
  std::map<std::pair<int, int>, std::vector<Target>> per_image;
  for (const Target& t : all) {
    if (!objects.empty() && std::find(objects.begin(), objects.end(), t.obj_id) == objects.end())
      continue;
    per_image[{t.scene_id, t.im_id}];
  }
  for (const Target& t : all) {
    auto it = per_image.find({t.scene_id, t.im_id});
    if (it != per_image.end()) it->second.push_back(t);
  }
  std::vector<PeerFrame> frames;
  std::map<int, SceneData> scenes;
  for (const auto& [key, targets] : per_image) {
    if (max_frames > 0 && static_cast<int>(frames.size()) >= max_frames) break;
    auto sit = scenes.find(key.first);
    if (sit == scenes.end()) sit = scenes.emplace(key.first, bop.ReadScene(key.first)).first;
    const SceneData& scene = sit->second;
    PeerFrame f;
    f.scene_id = key.first;
    f.im_id = key.second;
    f.frame = bop.LoadFrame(key.first, key.second, scene);
    CASCADE_INPUT_CHECK(f.frame.HasDepth(), f.frame.name + ": the benchmark needs depth");
    auto gt = scene.gt.find(key.second);
    if (gt != scene.gt.end()) f.gt = gt->second;
    auto info = scene.gt_info.find(key.second);
    if (info != scene.gt_info.end()) f.gt_info = info->second;
    f.targets = targets;
    frames.push_back(std::move(f));
  }
  return frames;
}

std::string ToString(PeerMethod method) {
  switch (method) {
    case PeerMethod::kCascadeHashing:
      return "cascade";
    case PeerMethod::kCascadePyramid:
      return "cascade-pyramid";
    case PeerMethod::kLinemod:
      return "linemod";
    case PeerMethod::kPpf:
      return "ppf";
    case PeerMethod::kLinemod3:
      return "linemod-3z";
    case PeerMethod::kPpfDrost:
      return "ppf-drost";
  }
  return "?";
}

PeerMethod ParsePeerMethod(const std::string& text) {
  for (PeerMethod m : AllPeerMethods())
    if (ToString(m) == text) return m;
  throw InputError("unknown method '" + text +
                   "' (cascade, cascade-pyramid, linemod, linemod-3z, ppf, ppf-drost)");
}

std::vector<PeerMethod> AllPeerMethods() {
  return {PeerMethod::kCascadeHashing,
          PeerMethod::kCascadePyramid,
          PeerMethod::kLinemod,
          PeerMethod::kLinemod3,
          PeerMethod::kPpf,
          PeerMethod::kPpfDrost};
}

std::vector<PeerRun> RunPeerMethod(PeerMethod method, const std::vector<ObjectModel>& loaded,
                                   const std::vector<PeerFrame>& frames,
                                   const PeerOptions& options) {
  CASCADE_INPUT_CHECK(!loaded.empty(), "peers: no objects loaded");
  switch (method) {
    case PeerMethod::kCascadeHashing:
      return RunCascade(false, loaded, frames, options);
    case PeerMethod::kCascadePyramid:
      return RunCascade(true, loaded, frames, options);
    case PeerMethod::kLinemod:
      return RunLinemod(loaded, frames, options, false);
    case PeerMethod::kLinemod3:
      return RunLinemod(loaded, frames, options, true);
    case PeerMethod::kPpf:
      return RunPpf(loaded, frames, options, false);
    case PeerMethod::kPpfDrost:
      return RunPpf(loaded, frames, options, true);
  }
  return {};
}

long PeakRssKb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

std::string SerializePeerRun(const PeerRun& r) {
  std::ostringstream s;
  s.precision(10);
  s << r.method << ' ' << IdList(r.loaded, ',') << ' ' << r.frames << ' ' << r.targets << ' '
    << r.correct << ' ' << r.rate << ' ' << r.pooled << ' ' << r.estimates << ' ' << r.setup_s
    << ' ' << r.peak_rss_kb << ' ' << r.frame_ms.size();
  for (double ms : r.frame_ms) s << ' ' << ms;
  return s.str();
}

PeerRun ParsePeerRun(const std::string& line) {
  std::istringstream s(line);
  PeerRun r;
  std::string ids;
  size_t n = 0;
  s >> r.method >> ids >> r.frames >> r.targets >> r.correct >> r.rate >> r.pooled >> r.estimates >>
      r.setup_s >> r.peak_rss_kb >> n;
  CASCADE_INPUT_CHECK(!s.fail(), "peers: bad run line '" + line + "'");
  std::stringstream is(ids);
  for (std::string item; std::getline(is, item, ',');) r.loaded.push_back(std::stoi(item));
  r.frame_ms.resize(n);
  for (double& ms : r.frame_ms) s >> ms;
  CASCADE_INPUT_CHECK(!s.fail(), "peers: bad run line '" + line + "'");
  return r;
}

namespace {

// Mean time per frame over the first n frames.
double MsOverFirst(const PeerRun& r, size_t n) {
  n = std::min(n, r.frame_ms.size());
  if (n == 0) return 0.0;
  return std::accumulate(r.frame_ms.begin(), r.frame_ms.begin() + n, 0.0) / n;
}

void DrawScaling(const fs::path& path, const std::vector<std::string>& methods,
                 const std::vector<int>& counts,
                 const std::map<std::string, std::map<int, double>>& ms) {
  const int w = 900, h = 560, left = 90, right = 230, top = 40, bottom = 70;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  // Logarithmic time axis over whole decades (the methods differ by up to two orders of
  // magnitude), grid lines at 1, 2 and 5 of each decade.
  double v_min = 1e30, v_max = 0;
  for (const auto& [m, series] : ms)
    for (const auto& [n, v] : series)
      if (v > 0) v_min = std::min(v_min, v), v_max = std::max(v_max, v);
  if (v_max <= 0) v_min = 1, v_max = 10;
  const double d_lo = std::floor(std::log10(v_min)), d_hi = std::ceil(std::log10(v_max) + 1e-9);
  const double d_top = std::max(d_hi, d_lo + 1);
  const int x_max =
      counts.empty() ? 1 : std::max(1, *std::max_element(counts.begin(), counts.end()));
  auto px = [&](double n) { return left + (n / x_max) * (w - left - right); };
  auto py = [&](double v) {
    const double f = (std::log10(std::max(v, 1e-9)) - d_lo) / (d_top - d_lo);
    return h - bottom - f * (h - top - bottom);
  };
  const cv::Scalar black(0, 0, 0), grey(210, 210, 210);
  for (double d = d_lo; d <= d_top + 1e-9; d += 1) {
    for (double k : {1.0, 2.0, 5.0}) {
      const double v = k * std::pow(10.0, d);
      if (std::log10(v) > d_top + 1e-9) break;
      cv::line(img, {left, int(py(v))}, {w - right, int(py(v))}, grey, 1);
      std::ostringstream t;
      t << v;
      cv::putText(img, t.str(), {8, int(py(v)) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                  cv::LINE_AA);
    }
  }
  for (int n = 0; n <= x_max; ++n) {
    cv::line(img, {int(px(n)), h - bottom}, {int(px(n)), h - bottom + 5}, black, 1);
    cv::putText(img, std::to_string(n), {int(px(n)) - 5, h - bottom + 22}, cv::FONT_HERSHEY_SIMPLEX,
                0.5, black, 1, cv::LINE_AA);
  }
  cv::line(img, {left, h - bottom}, {w - right, h - bottom}, black, 1);
  cv::line(img, {left, top}, {left, h - bottom}, black, 1);
  cv::putText(img, "objects loaded", {left + (w - left - right) / 2 - 60, h - 20},
              cv::FONT_HERSHEY_SIMPLEX, 0.6, black, 1, cv::LINE_AA);
  cv::putText(img, "time per frame [ms], log scale", {8, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, black,
              1, cv::LINE_AA);
  const cv::Scalar colors[] = {{200, 80, 0},  {0, 160, 0},   {0, 0, 220},
                               {0, 140, 255}, {160, 0, 160}, {100, 100, 100}};
  int li = 0;
  for (const std::string& m : methods) {
    const cv::Scalar c = colors[li % 6];
    const auto it = ms.find(m);
    if (it == ms.end()) continue;
    cv::Point prev(-1, -1);
    for (const auto& [n, v] : it->second) {
      const cv::Point p(int(px(n)), int(py(v)));
      if (prev.x >= 0) cv::line(img, prev, p, c, 2, cv::LINE_AA);
      cv::circle(img, p, 4, c, cv::FILLED, cv::LINE_AA);
      prev = p;
    }
    const int ly = top + 10 + 24 * li;
    cv::line(img, {w - right + 15, ly}, {w - right + 45, ly}, c, 2, cv::LINE_AA);
    cv::putText(img, m, {w - right + 52, ly + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
                cv::LINE_AA);
    ++li;
  }
  CASCADE_INPUT_CHECK(cv::imwrite(path.string(), img), "cannot write " + path.string());
}

}  // namespace

void WritePeerReport(const fs::path& out, const std::vector<PeerRun>& runs,
                     const std::string& setup_note) {
  fs::create_directories(out);
  std::vector<std::string> methods;
  std::vector<int> counts;
  size_t max_loaded = 0;
  for (const PeerRun& r : runs) {
    if (std::find(methods.begin(), methods.end(), r.method) == methods.end())
      methods.push_back(r.method);
    const int n = static_cast<int>(r.loaded.size());
    if (std::find(counts.begin(), counts.end(), n) == counts.end()) counts.push_back(n);
    max_loaded = std::max(max_loaded, r.loaded.size());
  }
  std::sort(counts.begin(), counts.end());
  // Scaling: per method, time over the frames every run of that method has (the same frames).
  std::map<std::string, size_t> common;
  for (const PeerRun& r : runs) {
    auto it = common.find(r.method);
    if (it == common.end())
      common[r.method] = r.frame_ms.size();
    else
      it->second = std::min(it->second, r.frame_ms.size());
  }
  std::map<std::string, std::map<int, double>> scaling;
  for (const PeerRun& r : runs)
    scaling[r.method][static_cast<int>(r.loaded.size())] = MsOverFirst(r, common[r.method]);
  double linemod_ms = 0.0;
  for (const PeerRun& r : runs)
    if (r.method == "linemod" && r.loaded.size() == max_loaded) linemod_ms = r.MsPerFrame();
  auto ratio = [&](double ms) { return linemod_ms > 0 ? ms / linemod_ms : NAN; };

  std::ofstream csv(out / "peers.csv");
  csv << "method,objects_loaded,obj_ids,frames,targets,correct,recognition_rate,pooled_rate,"
         "estimates,ms_per_frame,ratio_to_linemod,setup_s,peak_rss_mb\n";
  for (const PeerRun& r : runs)
    csv << r.method << ',' << r.loaded.size() << ',' << IdList(r.loaded, ' ') << ',' << r.frames
        << ',' << r.targets << ',' << r.correct << ',' << r.rate << ',' << r.pooled << ','
        << r.estimates << ',' << r.MsPerFrame() << ','
        << (r.loaded.size() == max_loaded ? ratio(r.MsPerFrame()) : NAN) << ',' << r.setup_s << ','
        << r.peak_rss_kb / 1024.0 << '\n';
  CASCADE_INPUT_CHECK(csv.good(), "cannot write " + (out / "peers.csv").string());

  std::ostringstream md;
  md << "# Peers side by side\n\n" << setup_note << "\n\n";
  md << "| method | objects | frames | targets | recognition @ k_m 0.10 [%] | pooled [%] | "
        "time/frame [ms] | x cv::linemod | peak RSS [MB] | setup [s] |";
  for (int n : counts) md << " ms/frame, " << n << " loaded |";
  md << "\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|";
  for (size_t i = 0; i < counts.size(); ++i) md << "---:|";
  md << '\n';
  char buf[512];
  for (const PeerRun& r : runs) {
    if (r.loaded.size() != max_loaded) continue;
    const double x = ratio(r.MsPerFrame());
    char x_text[32] = "-";  // linemod not run
    if (std::isfinite(x)) std::snprintf(x_text, sizeof x_text, "%.2f", x);
    std::snprintf(buf, sizeof buf, "| %s | %zu | %d | %d | %.1f | %.1f | %.0f | %s | %.0f | %.1f |",
                  r.method.c_str(), r.loaded.size(), r.frames, r.targets, 100 * r.rate,
                  100 * r.pooled, r.MsPerFrame(), x_text, r.peak_rss_kb / 1024.0, r.setup_s);
    md << buf;
    for (int n : counts) {
      auto it = scaling[r.method].find(n);
      if (it == scaling[r.method].end())
        md << " - |";
      else {
        std::snprintf(buf, sizeof buf, " %.0f |", it->second);
        md << buf;
      }
    }
    md << '\n';
  }
  std::ofstream(out / "peers.md") << md.str();
  DrawScaling(out / "scaling.png", methods, counts, scaling);
}

}  // namespace cascade
