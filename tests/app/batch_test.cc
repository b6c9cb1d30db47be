// Batch evaluation end to end on tiny synthetic BOP datasets of the default parts (coarse
// templates, a few frames), `cascade eval` as a user runs it, --resume after an interruption, a
// broken image, a T-LESS-like camera, and the LM-O sample's real models.
#include "app/batch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/errors.h"
#include "eval/eval.h"
#include "io/io.h"
#include "pipeline/pipeline.h"
#include "support/run_cascade.h"
#include "synth/synth.h"
#include "templatedb/templatedb.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;

constexpr int kTPipe = 5, kBracket = 9;

fs::path TempDir(const std::string& name) { return test::FreshDir("eval_batch", name); }

using test::RunCascade;
using Result = test::CommandResult;

std::vector<std::string> Lines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// A results CSV line without its last column (time, which differs between runs).
std::string WithoutTime(const std::string& line) { return line.substr(0, line.rfind(',')); }

// A tiny dataset (Kinect camera unless given) and a coarse DB (20 deg steps: 450 templates per
// object), trained for the dataset's camera.
struct TinySet {
  fs::path dataset;
  std::shared_ptr<TemplateDb> db;
  std::vector<ObjectModel> models;
  fs::path db_path;
};

TinySet MakeTinySet(const fs::path& dir, int scenes, int frames,
                    const Camera& camera = Camera::KinectV1()) {
  SynthOptions o = BenchScenePreset({kTPipe, kBracket}, /*seed=*/5, /*boxes=*/1, /*cylinders=*/1,
                                    /*max_occlusion=*/0.2, {550, 850, 35, 65});
  o.num_scenes = scenes;
  o.frames_per_scene = frames;
  o.camera = camera;
  TinySet set;
  set.dataset = dir / "dataset";
  Synthesizer synth(o);
  synth.WriteDataset(set.dataset);
  set.models = LoadObjectModels(set.dataset / "models");
  TrainingOptions training;
  training.viewpoints = ViewpointOptions::Hemisphere();
  const double step = 20.0 * M_PI / 180;
  training.viewpoints.azimuth_step = training.viewpoints.elevation_step =
      training.viewpoints.inplane_step = step;
  set.db = std::make_shared<TemplateDb>(
      TrainTemplateDb(set.models, Camera::KinectV1(), training, HashingOptions()));
  set.db_path = dir / "templates.db";
  SaveTemplateDb(set.db_path, *set.db);
  return set;
}

BatchOptions Options(const TinySet& set, const fs::path& out) {
  BatchOptions b;
  b.dataset = set.dataset;
  b.out = out;
  b.progress = false;
  b.templates_name = "templates.db";
  return b;
}

TEST(EvalBatch, CommandWritesEveryOutputWithPlausibleRecall) {
  const fs::path dir = TempDir("cli");
  const TinySet set = MakeTinySet(dir, 2, 2);
  const fs::path out = dir / "out";
  const Result r = RunCascade("eval --dataset " + set.dataset.string() + " --templates " +
                              set.db_path.string() + " --refine pso --out " + out.string() +
                              " --loaded-objects 1,2 --loaded-objects-images 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("recognition rate at k_m = 0.10"), std::string::npos) << r.output;
  for (const char* name :
       {"cascade_dataset-test.csv", "errors.csv", "recognition.csv", "recognition.md",
        "recognition_vs_km.png", "timing.csv", "report.md", "loaded_objects.csv", "scaling.png",
        "detections.csv", "precision_recall.png"})
    EXPECT_TRUE(fs::exists(out / name)) << name;

  // The results read back through the project's BOP reader, with one time per image.
  const std::vector<PoseEstimate> results = ReadResultsCsv(out / "cascade_dataset-test.csv");
  const std::vector<ImageRecord> images = ReadTimingCsv(out / "timing.csv");
  ASSERT_EQ(images.size(), 4u);
  int detections = 0;
  for (const ImageRecord& im : images) {
    EXPECT_TRUE(im.ok);
    EXPECT_GT(im.detect_ms, 0);
    detections += im.detections;
  }
  EXPECT_EQ(static_cast<int>(results.size()), detections);
  const std::vector<ScoredDetection> scored = ReadScoredCsv(out / "detections.csv");
  EXPECT_EQ(static_cast<int>(scored.size()), detections);
  // Each refined detection carries the parts of its final score: score = verify x agreement.
  const auto part = [](const ScoredDetection& d, const std::string& name) {
    const auto& names = ScoredParts();
    return d.parts.at(std::find(names.begin(), names.end(), name) - names.begin());
  };
  for (const ScoredDetection& d : scored) {
    ASSERT_EQ(d.parts.size(), ScoredParts().size());
    EXPECT_NEAR(d.score, part(d, "verify") * part(d, "agreement"), 1e-3);
    EXPECT_GE(part(d, "depth"), 0.0);
    EXPECT_EQ(part(d, "polished"), 0.0);  // --refine pso
  }
  for (const PoseEstimate& e : results) EXPECT_GT(e.time_s, 0);

  // 2 objects x 4 images; coarse templates find about half of them (measured 4-6 of 8).
  const std::vector<TargetRecord> rows = ReadErrorsCsv(out / "errors.csv");
  ASSERT_EQ(rows.size(), 8u);
  const RecognitionTable table = ComputeRecognition(rows, EvalOptions().km);
  const int k = table.KmIndex(0.1);
  EXPECT_GE(table.pooled.correct[k], 2) << r.output;
  for (const TargetRecord& row : rows) {
    if (!row.detected) continue;
    EXPECT_EQ(row.vsd.size(), 10u);
    EXPECT_EQ(row.symmetric, row.obj_id == kTPipe);
  }
  std::ifstream report(out / "report.md");
  std::stringstream text;
  text << report.rdbuf();
  for (const char* link :
       {"(errors.csv)", "(recognition_vs_km.png)", "(timing.csv)", "(precision_recall.png)", "AR"})
    EXPECT_NE(text.str().find(link), std::string::npos) << link;
}

// --explain: one row of misses.csv per missed target (errors.csv's rows not within 0.1 d), a
// table in the report; refused with --resume.
TEST(EvalBatch, ExplainSaysWhyEachMissedTargetWasMissed) {
  const fs::path dir = TempDir("explain");
  const TinySet set = MakeTinySet(dir, 2, 2);
  const fs::path out = dir / "out";
  const std::string args = "eval --dataset " + set.dataset.string() + " --templates " +
                           set.db_path.string() + " --refine pso --no-vsd --explain --out " +
                           out.string();
  const Result r = RunCascade(args);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("missed targets: no candidate"), std::string::npos) << r.output;
  int missed = 0;
  for (const TargetRecord& row : ReadErrorsCsv(out / "errors.csv"))
    missed += !(row.pose_error < 0.1 * row.diameter);
  std::ifstream csv(out / "misses.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "scene_id,im_id,obj_id,gt_index,visib_fract,cause");
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 5) << "six fields: " << line;
    bool known = false;
    for (int c = 0; c < kNumMissCauses; ++c)
      known |= line.size() > ToString(static_cast<MissCause>(c)).size() &&
               line.ends_with("," + ToString(static_cast<MissCause>(c)));
    EXPECT_TRUE(known) << line;
  }
  EXPECT_EQ(rows, missed);
  std::ifstream report(out / "report.md");
  std::stringstream text;
  text << report.rdbuf();
  EXPECT_NE(text.str().find("## Why targets were missed"), std::string::npos);

  const Result resumed = RunCascade(args + " --resume");
  EXPECT_EQ(resumed.code, 2) << resumed.output;
  EXPECT_NE(resumed.output.find("--explain"), std::string::npos) << resumed.output;
}

TEST(EvalBatch, BadInputExitsWithTwoAndNamesIt) {
  const fs::path dir = TempDir("bad");
  Result r = RunCascade("eval --dataset " + (dir / "missing").string() +
                        " --templates x.db --out " + (dir / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("missing"), std::string::npos) << r.output;
  r = RunCascade("eval --dataset " + dir.string() + " --templates x.db --scenes 1,a --out " +
                 (dir / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--scenes"), std::string::npos) << r.output;
}

// A split whose images all fail (no depth images) is an error of the input, with --quiet too:
// exit 2 and the first image's failure, the outputs still written.
TEST(EvalBatch, EveryImageFailingExitsWithTwoAndSaysWhy) {
  const fs::path dir = TempDir("all_failed");
  const TinySet set = MakeTinySet(dir, 1, 2);
  int removed = 0;
  for (const auto& e : fs::recursive_directory_iterator(set.dataset / "test"))
    if (e.path().parent_path().filename() == "depth") {
      fs::remove(e.path());
      ++removed;
    }
  ASSERT_EQ(removed, 2);
  const fs::path out = dir / "out";
  const Result r = RunCascade("eval --dataset " + set.dataset.string() + " --templates " +
                              set.db_path.string() + " --out " + out.string() + " --quiet");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("every one of the 2 images failed"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("depth"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(out / "errors.csv"));
}

TEST(EvalBatch, ResumeAfterInterruptionGivesExactlyTheRowsOfOneRun) {
  const fs::path dir = TempDir("resume");
  const TinySet set = MakeTinySet(dir, 1, 4);
  const DetectorOptions detector;  // no refinement: deterministic and quick

  const BatchSummary full =
      RunBatchEvaluation(Options(set, dir / "full"), set.db, set.models, detector);
  ASSERT_EQ(full.images, 4);

  // Interrupted after two images, then killed half-way through the third: its results and errors
  // rows are there, its timing row is not, and the last line is cut short.
  BatchOptions part = Options(set, dir / "part");
  part.max_images = 2;
  RunBatchEvaluation(part, set.db, set.models, detector);
  const std::string results_name = ResultsFileName(part);
  {
    const std::string row = "1,2,9,0.9,1 0 0 0 1 0 0 0 1,0 0 600,0.5";
    std::ofstream(dir / "part" / results_name, std::ios::app) << row << "\n" << row.substr(0, 12);
    std::ofstream(dir / "part" / "errors.csv", std::ios::app) << "1,2,5,0,0,1,96.9";
    std::ofstream(dir / "part" / "timing.csv", std::ios::app) << "1,2,ok,2";
  }
  BatchOptions resume = Options(set, dir / "part");
  resume.resume = true;
  const BatchSummary resumed = RunBatchEvaluation(resume, set.db, set.models, detector);
  EXPECT_EQ(resumed.images_skipped, 2);
  EXPECT_EQ(resumed.images_run, 2);
  EXPECT_EQ(resumed.images, 4);

  const std::vector<std::string> a = Lines(dir / "full" / results_name);
  const std::vector<std::string> b = Lines(dir / "part" / results_name);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(WithoutTime(a[i]), WithoutTime(b[i])) << i;
  EXPECT_EQ(Lines(dir / "full" / "errors.csv"), Lines(dir / "part" / "errors.csv"));
  std::set<std::pair<int, int>> seen;
  for (const ImageRecord& im : ReadTimingCsv(dir / "part" / "timing.csv"))
    EXPECT_TRUE(seen.insert({im.scene_id, im.im_id}).second) << "image twice";
  EXPECT_EQ(seen.size(), 4u);
  EXPECT_EQ(resumed.recognition.pooled.correct, full.recognition.pooled.correct);

  // A failed image is recorded and the others go on.
  fs::path broken = set.dataset / "test" / "000001" / "depth" / "000001.png";
  std::ofstream(broken, std::ios::trunc) << "not a png";
  const BatchSummary with_failure =
      RunBatchEvaluation(Options(set, dir / "broken"), set.db, set.models, detector);
  EXPECT_EQ(with_failure.images, 4);
  EXPECT_EQ(with_failure.images_failed, 1);
  int failed_rows = 0;
  for (const TargetRecord& r : ReadErrorsCsv(dir / "broken" / "errors.csv")) {
    if (r.failure.empty()) continue;
    ++failed_rows;
    EXPECT_EQ(r.im_id, 1);
    EXPECT_FALSE(r.detected);
    EXPECT_NE(r.failure.find("000001.png"), std::string::npos) << r.failure;
  }
  EXPECT_GE(failed_rows, 1);

  // Wrong ids are input errors naming them.
  BatchOptions bad = Options(set, dir / "bad");
  bad.objects = {42};
  EXPECT_THROW(RunBatchEvaluation(bad, set.db, set.models, detector), InputError);
  bad.objects = {};
  bad.scenes = {7};
  try {
    RunBatchEvaluation(bad, set.db, set.models, detector);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene 7"), std::string::npos) << e.what();
  }
}

TEST(EvalBatch, TLessStyleCameraAndDepthScale) {
  // 720x540, depth stored in 0.1 mm, another focal length than the templates' Kinect camera.
  const fs::path dir = TempDir("tless");
  const Camera tless(1075.65, 1073.90, 360.0, 270.0, 720, 540, 0.1);
  const TinySet set = MakeTinySet(dir, 1, 2, tless);
  const SceneData scene = BopDataset(set.dataset).ReadScene(1);
  ASSERT_EQ(scene.cameras.at(0).depth_scale, 0.1);
  ASSERT_EQ(scene.cameras.at(0).width, 720);
  const BatchSummary s =
      RunBatchEvaluation(Options(set, dir / "out"), set.db, set.models, DetectorOptions());
  EXPECT_EQ(s.images, 2);
  EXPECT_EQ(s.images_failed, 0);
  const int k = s.recognition.KmIndex(0.1);
  EXPECT_GE(s.recognition.pooled.correct[k], 1);
  for (const TargetRecord& r : ReadErrorsCsv(dir / "out" / "errors.csv"))
    EXPECT_EQ(r.image_width, 720);
}

TEST(EvalLmo, GroundTruthPosesOnRealModelsAndCsvThroughTheBopReader) {
  const fs::path root = fs::path(CASCADE_SHARED_DATA_DIR) / "lmo";
  if (!fs::is_directory(root))
    GTEST_SKIP() << "LM-O sample not found at " << root << "; skipping the real-data test";
  const BopDataset dataset(root);
  const std::vector<Target> targets = dataset.ReadTargets();
  ASSERT_FALSE(targets.empty());
  const int scene_id = targets[0].scene_id, im_id = targets[0].im_id;
  const SceneData scene = dataset.ReadScene(scene_id);
  // Ape (asymmetric) and eggbox (declared symmetric).
  const std::vector<ObjectModel> models = LoadObjectModels(root / "models", {1, 10});
  const EvalOptions o;
  const EvalModelSet set(models, o);
  ASSERT_TRUE(set.Find(10)->symmetric());
  ASSERT_FALSE(set.Find(1)->symmetric());

  // Estimates: the ground truth, the eggbox turned by its declared symmetry, both 2 mm off.
  std::vector<PoseEstimate> estimates;
  std::vector<Target> image_targets;
  for (const Target& t : targets)
    if (t.scene_id == scene_id && t.im_id == im_id && (t.obj_id == 1 || t.obj_id == 10))
      image_targets.push_back(t);
  ASSERT_FALSE(image_targets.empty());
  for (const GtInstance& g : scene.gt.at(im_id)) {
    if (g.obj_id != 1 && g.obj_id != 10) continue;
    PoseEstimate e;
    e.scene_id = scene_id;
    e.im_id = im_id;
    e.obj_id = g.obj_id;
    e.score = 0.9;
    e.cam_from_model = g.cam_from_model;
    if (g.obj_id == 10) e.cam_from_model = e.cam_from_model * models[1].symmetries_discrete.at(0);
    e.cam_from_model.translation.x() += 2.0;
    e.time_s = 0.5;
    estimates.push_back(e);
  }
  const fs::path dir = TempDir("lmo");
  WriteResultsCsv(dir / "cascade_lmo-test.csv", estimates);
  const std::vector<PoseEstimate> back = ReadResultsCsv(dir / "cascade_lmo-test.csv");
  ASSERT_EQ(back.size(), estimates.size());
  const ImageEvaluation r =
      EvaluateImage(image_targets, scene.gt.at(im_id), scene.gt_info.at(im_id), back, cv::Mat(),
                    scene.cameras.at(im_id), set, o);
  ASSERT_FALSE(r.targets.empty());
  for (const TargetRecord& t : r.targets) {
    EXPECT_TRUE(t.detected);
    EXPECT_LT(t.pose_error, 2.0 + 1e-6);  // ADD = 2 for the ape; ADI <= 2 for the eggbox
    EXPECT_NEAR(t.mssd, 2.0, 1e-3);
    EXPECT_GE(t.visib_fract, 0.0);
    EXPECT_TRUE(t.vsd.empty());  // the sample has no depth
  }
  EXPECT_EQ(r.false_positives, 0);
  EXPECT_EQ(ComputeRecognition(r.targets, {0.1}).pooled.rate[0], 1.0);
}

}  // namespace
}  // namespace cascade
