// Writes the seed corpora of the fuzz targets, one folder per target under OUT_DIR, from the
// project's own test data: the test object (trained into a coarse template DB and pyramid), small
// frame folders, meshes in the three formats, BOP scene files and eval outputs written by the
// project's writers, the YAML configs under configs/, and the real data's JSON files when
// ../shared/data is there.
//
//   fuzz_seeds OUT_DIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "chamfer/chamfer.h"
#include "core/binary_io.h"
#include "edgelets/edgelets.h"
#include "eval/eval.h"
#include "fuzz_util.h"
#include "io/io.h"
#include "pyramid/pyramid.h"
#include "render/render.h"
#include "templatedb/templatedb.h"
#include "templates/templates.h"
#include "templates/test_object.h"

namespace {

namespace fs = std::filesystem;
using cascade::fuzz::Join;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class SeedWriter {
 public:
  explicit SeedWriter(fs::path root) : root_(std::move(root)) {}
  void Add(const std::string& target, const std::string& name, const std::string& bytes) {
    fs::create_directories(root_ / target);
    cascade::fuzz::WriteBytes(root_ / target / name, bytes);
    ++count_;
  }
  fs::path Temp(const std::string& name) const {
    fs::create_directories(root_ / ".work");
    return root_ / ".work" / name;
  }
  int count() const { return count_; }

 private:
  fs::path root_;
  int count_ = 0;
};

std::string Png(const cv::Mat& image) {
  std::vector<uchar> buffer;
  cv::imencode(".png", image, buffer);
  return std::string(buffer.begin(), buffer.end());
}

void FrameSeeds(SeedWriter& w, const fs::path& shared) {
  const std::string camera = R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1.0})";
  const std::string camera_bop =
      R"({"cx": 32.0, "cy": 24.0, "fx": 50.0, "fy": 50.0, "width": 64, "height": 48,)"
      R"( "depth_scale": 0.1})";
  cv::Mat rgb(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::rectangle(rgb, {10, 10, 20, 15}, cv::Scalar(200, 100, 50), -1);
  cv::Mat depth(48, 64, CV_16U, cv::Scalar(700));
  cv::rectangle(depth, {10, 10, 20, 15}, cv::Scalar(650), -1);
  depth(cv::Rect(0, 0, 5, 5)).setTo(0);
  w.Add("frame_folder", "colour", Join({Png(rgb), Png(depth), camera}));
  w.Add("frame_folder", "bop_camera", Join({Png(rgb), Png(depth), camera_bop}));
  cv::Mat gray(48, 64, CV_8U, cv::Scalar(90));
  w.Add("frame_folder", "gray", Join({Png(gray), Png(depth), camera}));
  w.Add("frame_folder", "no_depth", Join({Png(rgb), "", camera}));
  for (const char* frame : {"lm_cat0", "icbin/scene1_1"}) {
    const fs::path cam = shared / "real" / frame / "camera.json";
    if (fs::exists(cam))
      w.Add("frame_folder", std::string("camera_") + frame[0],
            Join({Png(rgb), Png(depth), ReadAll(cam)}));
  }
}

void MeshSeeds(SeedWriter& w) {
  const cascade::ObjectModel blob = cascade::testing::MakeTestObject(1);
  const fs::path ply = w.Temp("blob.ply");
  cascade::WritePly(ply, blob.mesh);
  w.Add("mesh", "binary_ply", std::string(1, '\0') + ReadAll(ply));
  w.Add("mesh", "ascii_ply",
        std::string(1, '\0') +
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n10 0 0\n0 10 0\n3 0 1 2\n");
  w.Add("mesh", "obj",
        std::string(1, '\1') +
            "# a square\nv 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nvn 0 0 1\nf 1//1 2//1 3//1\n"
            "f 1/1/1 3/1/1 4/1/1\nf -4 -2 -1\n");
  w.Add("mesh", "ascii_stl",
        std::string(1, '\2') +
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\n"
            "vertex 0 10 0\nendloop\nendfacet\nendsolid t\n");
  std::string stl(80, ' ');
  const uint32_t facets = 1;
  stl.append(reinterpret_cast<const char*>(&facets), 4);
  const float tri[12] = {0, 0, 1, 0, 0, 0, 10, 0, 0, 0, 10, 0};
  stl.append(reinterpret_cast<const char*>(tri), sizeof(tri));
  stl.append(2, '\0');
  w.Add("mesh", "binary_stl", std::string(1, '\2') + stl);
}

void ModelsInfoSeeds(SeedWriter& w, const fs::path& shared) {
  std::map<int, cascade::ModelInfo> info;
  cascade::ModelInfo a;
  a.id = 1;
  a.diameter = 120.5;
  a.min = {-40, -25, -15};
  a.size = {95, 50, 65};
  cascade::ModelInfo b = a;
  b.id = 2;
  b.symmetries_discrete.push_back(cascade::Rigid3d(
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix(), {0, 0, 1.5}));
  cascade::ModelInfo c = a;
  c.id = 3;
  cascade::ContinuousSymmetry s;
  s.axis = Eigen::Vector3d::UnitZ();
  c.symmetries_continuous.push_back(s);
  info = {{1, a}, {2, b}, {3, c}};
  const fs::path path = w.Temp("models_info.json");
  cascade::WriteModelsInfo(path, info);
  w.Add("models_info", "written", ReadAll(path));
  const fs::path lmo = shared / "lmo" / "models" / "models_info.json";
  if (fs::exists(lmo)) w.Add("models_info", "lmo", ReadAll(lmo));
}

void SceneSeeds(SeedWriter& w) {
  std::map<int, cascade::Camera> cameras = {{0, cascade::Camera::KinectV1()},
                                            {3, cascade::Camera::KinectV1()}};
  std::map<int, std::vector<cascade::GtInstance>> gt;
  cascade::GtInstance g;
  g.obj_id = 5;
  g.cam_from_model = cascade::Rigid3d(
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix(), {10, -20, 700});
  gt[0] = {g, g};
  gt[3] = {g};
  std::map<int, std::vector<cascade::GtInfo>> info;
  cascade::GtInfo i;
  i.bbox_obj = {10, 20, 30, 40};
  i.bbox_visib = {12, 22, 20, 30};
  i.px_count_all = 900;
  i.px_count_valid = 880;
  i.px_count_visib = 600;
  i.visib_fract = 0.66;
  info[0] = {i, i};
  info[3] = {i};
  std::vector<cascade::Target> targets = {{1, 0, 5, 2}, {1, 3, 5, 1}};
  const fs::path dir = w.Temp("scene");
  fs::create_directories(dir);
  cascade::WriteSceneCamera(dir / "c.json", cameras);
  cascade::WriteSceneGt(dir / "g.json", gt);
  cascade::WriteSceneGtInfo(dir / "i.json", info);
  cascade::WriteTargets(dir / "t.json", targets);
  const std::string c = ReadAll(dir / "c.json"), gj = ReadAll(dir / "g.json"),
                    ij = ReadAll(dir / "i.json"), tj = ReadAll(dir / "t.json");
  w.Add("bop_scene", "full", Join({c, gj, ij, tj}));
  w.Add("bop_scene", "camera_only", Join({c, "", "", ""}));
  w.Add("bop_scene", "no_info", Join({c, gj, "", tj}));
}

void DatabaseSeeds(SeedWriter& w) {
  constexpr double kDeg = M_PI / 180;
  const cascade::ObjectModel blob = cascade::testing::MakeTestObject(1);
  cascade::TrainingOptions training;
  training.viewpoints = cascade::ViewpointOptions::Hemisphere();
  training.viewpoints.azimuth_step = 120 * kDeg;
  training.viewpoints.elevation_step = 60 * kDeg;
  training.viewpoints.inplane_step = 80 * kDeg;
  training.template_size = 48;
  training.num_normal_features = training.num_gradient_features = 16;
  cascade::HashingOptions hashing;
  hashing.num_tables = 4;
  hashing.depth_bins = 1;
  hashing.num_candidates = 200;
  hashing.min_tables_per_template = 2;
  hashing.max_coverage_tables = 2;
  const cascade::TemplateDb db =
      cascade::TrainTemplateDb({blob}, cascade::Camera::KinectV1(), training, hashing);
  const fs::path db_path = w.Temp("templates.tdb");
  cascade::SaveTemplateDb(db_path, db);
  const std::string file = ReadAll(db_path);
  const std::string payload =
      file.substr(cascade::kBinaryHeaderSize, file.size() - cascade::kBinaryHeaderSize - 8);
  w.Add("template_db", "file", std::string(1, '\3') + file);
  w.Add("template_db", "payload", std::string(1, '\2') + payload);
  w.Add("template_db", "payload_no_masks", std::string(1, '\0') + payload);

  cascade::PyramidOptions o;
  o.grid.latitude_min = 20 * kDeg;
  o.grid.latitude_max = 70 * kDeg;
  o.grid.latitude_step = 25 * kDeg;
  o.grid.longitude_step = 90 * kDeg;
  o.grid.radius_min = o.grid.radius_max = 600;
  o.max_levels = 2;
  o.search.num_levels = 2;
  cascade::Renderer renderer;
  const int index = renderer.AddModel(blob);
  const cascade::TemplatePyramid pyramid =
      cascade::BuildTemplatePyramid(blob, renderer, index, cascade::Camera::KinectV1(), o);
  const fs::path pyr_path = w.Temp("pyramid.tpy");
  cascade::SaveTemplatePyramid(pyr_path, pyramid);
  const std::string pfile = ReadAll(pyr_path);
  w.Add("pyramid_db", "file", std::string(1, '\1') + pfile);
  w.Add("pyramid_db", "payload",
        std::string(1, '\0') + pfile.substr(cascade::kBinaryHeaderSize,
                                            pfile.size() - cascade::kBinaryHeaderSize - 8));

  // An inspection tree (cascade inspect --tree) of 27 templates.
  const cascade::Rigid3d reference(cascade::LookAtRotation(0.3, 0.9, 0.0),
                                   Eigen::Vector3d(0, 0, 500));
  cascade::InspectOptions io;
  io.tree.max_top_nodes = 2;
  const cascade::ChamferTree tree = cascade::BuildInspectionTree(
      blob, cascade::Camera::KinectV1(), reference,
      cascade::ParsePoseRanges("rho:-4:4:4,eps:-4:4:4,lambda:-4:4:4", "seeds"), io);
  const fs::path tree_path = w.Temp("part.tree");
  cascade::WriteChamferTree(tree_path, tree, 7);
  const std::string tfile = ReadAll(tree_path);
  w.Add("inspection_tree", "file", std::string(1, '\1') + tfile);
  w.Add("inspection_tree", "payload",
        std::string(1, '\0') + tfile.substr(cascade::kBinaryHeaderSize,
                                            tfile.size() - cascade::kBinaryHeaderSize - 8));

  // An edgelet codebook of a few views, one bounce per step (a small file).
  cascade::EdgeletTrainOptions eo;
  eo.views.view_step = 70.0 * M_PI / 180;
  eo.object_sizes = {80};
  eo.tracing.bounce = 1;
  eo.verify_points = 20;
  eo.interior_points = 10;
  const cascade::EdgeletCodebook book =
      cascade::TrainEdgeletCodebook({blob}, cascade::Camera::KinectV1(), eo);
  const fs::path book_path = w.Temp("parts.edgelets");
  cascade::WriteEdgeletCodebook(book_path, book);
  const std::string bfile = ReadAll(book_path);
  w.Add("edgelet_codebook", "file", std::string(1, '\1') + bfile);
  w.Add("edgelet_codebook", "payload",
        std::string(1, '\0') + bfile.substr(cascade::kBinaryHeaderSize,
                                            bfile.size() - cascade::kBinaryHeaderSize - 8));
}

// Each YAML file of configs/ whole, and each top-level section of it on its own (small inputs
// fuzz faster and reach every section's keys).
void ConfigSeeds(SeedWriter& w, const fs::path& configs) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(configs, ec)) {
    if (e.path().extension() != ".yaml") continue;
    const std::string text = ReadAll(e.path());
    const std::string stem = e.path().stem().string();
    w.Add("config", stem + ".yaml", text);
    std::istringstream in(text);
    std::string line, section, name;
    auto flush = [&] {
      if (!name.empty()) w.Add("config", stem + "_" + name, section);
      section.clear();
    };
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] != ' ' && line[0] != '#' &&
          line.find(':') != std::string::npos) {
        flush();
        name = line.substr(0, line.find(':'));
      }
      section += line + "\n";
    }
    flush();
  }
  w.Add("config", "small", "training:\n  views: sphere\n  step_deg: 12\npso:\n  seed: 3\n");
}

void ResultsSeeds(SeedWriter& w) {
  cascade::PoseEstimate e;
  e.scene_id = 1;
  e.im_id = 2;
  e.obj_id = 5;
  e.score = 0.91;
  e.cam_from_model = cascade::Rigid3d(Eigen::Matrix3d::Identity(), {1, 2, 700});
  e.time_s = 0.25;
  const fs::path results = w.Temp("results.csv");
  cascade::WriteResultsCsv(results, {e, e});
  w.Add("results_csv", "results", std::string(1, '\0') + ReadAll(results));

  cascade::TargetRecord hit;
  hit.scene_id = 1;
  hit.im_id = 2;
  hit.obj_id = 5;
  hit.diameter = 110;
  hit.detected = true;
  hit.score = 0.8;
  hit.pose_error = hit.rotation_error = hit.translation_error = hit.mssd = hit.mspd = 3.5;
  hit.vsd = {0.1, 0.2};
  cascade::TargetRecord miss = hit;
  miss.detected = false;
  miss.pose_error = cascade::kNoError;
  miss.vsd.clear();
  miss.failure = "depth/000002.png: missing";
  const fs::path errors = w.Temp("errors.csv");
  fs::remove(errors);
  cascade::AppendErrorsCsv(errors, {hit, miss}, {0.05, 0.1});
  w.Add("results_csv", "errors", std::string(1, '\1') + ReadAll(errors));

  cascade::ImageRecord im;
  im.scene_id = 1;
  im.im_id = 2;
  im.targets = 2;
  im.detections = 3;
  im.detect_ms = 120.5;
  const fs::path timing = w.Temp("timing.csv");
  fs::remove(timing);
  cascade::AppendTimingCsv(timing, {im, im});
  w.Add("results_csv", "timing", std::string(1, '\2') + ReadAll(timing));

  const fs::path scored = w.Temp("detections.csv");
  fs::remove(scored);
  cascade::AppendScoredCsv(scored, {{1, 2, 5, 0.9, true}, {1, 2, 6, 0.4, false}});
  w.Add("results_csv", "scored", std::string(1, '\3') + ReadAll(scored));

  cascade::FrameDetections d;
  d.frame = "frame";
  d.time_ms = {{"features", 12.5}, {"total", 80}};
  d.counts = {{"windows", 1000}};
  cascade::DetectionRecord r;
  r.obj_id = 5;
  r.score = 0.9;
  r.bbox = {10, 20, 30, 40};
  r.template_id = 7;
  r.cam_from_model = e.cam_from_model;
  r.refine = cascade::RefineRecord{0.7, 0.9, 12, "stalled", 1, 3};
  r.score_parts = {{"depth", 0.9}, {"silhouette", 0.8}};
  d.detections = {r};
  const fs::path json = w.Temp("detections.json");
  cascade::WriteDetectionsJson(json, d);
  w.Add("results_csv", "detections_json", std::string(1, '\4') + ReadAll(json));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const fs::path out = argv[1];
  const fs::path source = CASCADE_SOURCE_DIR;
  const fs::path shared = source / ".." / "shared" / "data";
  try {
    SeedWriter w(out);
    FrameSeeds(w, shared);
    MeshSeeds(w);
    ModelsInfoSeeds(w, shared);
    SceneSeeds(w);
    DatabaseSeeds(w);
    ConfigSeeds(w, source / "configs");
    ResultsSeeds(w);
    std::error_code ec;
    fs::remove_all(out / ".work", ec);
    std::printf("%d seeds under %s\n", w.count(), out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
