// The batch runner behind `cascade eval`, in the steps RunBatchEvaluation takes: choose the
// objects, plan the images, prepare the outputs (resume), run the images, aggregate the files, the
// loaded-objects study, and the tables, plot and report. See app/batch.h for resumability.
#include "app/batch.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/errors.h"
#include "core/progress.h"
#include "pipeline/pipeline.h"
#include "templatedb/templatedb.h"

namespace cascade {

namespace fs = std::filesystem;

std::string ResultsFileName(const BatchOptions& options) {
  fs::path root = options.dataset;
  if (root.filename().empty()) root = root.parent_path();
  std::string name = root.filename().string();
  if (name.empty() || name == "." || name == "..")
    name = fs::weakly_canonical(root).filename().string();
  return options.method + "_" + name + "-" + options.split + ".csv";
}

namespace {

using ImageKey = std::pair<int, int>;  // scene_id, im_id

// Keeps the header and the complete lines (ending in a newline) whose first two fields are a done
// image; rewrites the file through a temporary file. Missing files stay missing.
void CutToDoneImages(const fs::path& path, const std::set<ImageKey>& done) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  std::string out;
  size_t pos = 0;
  bool header = true;
  while (pos < text.size()) {
    const size_t end = text.find('\n', pos);
    if (end == std::string::npos) break;  // a line cut short by the interruption
    const std::string line = text.substr(pos, end - pos + 1);
    pos = end + 1;
    if (header) {
      out += line;
      header = false;
      continue;
    }
    int scene = 0, im = 0;
    if (std::sscanf(line.c_str(), "%d,%d,", &scene, &im) == 2 && done.count({scene, im}))
      out += line;
  }
  WriteTextAtomic(path, out);
}

// Image keys of the complete rows (ending in a newline) of timing.csv.
std::set<ImageKey> DoneImages(const fs::path& timing) {
  std::set<ImageKey> done;
  std::ifstream in(timing, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  size_t pos = text.find('\n');  // after the header
  while (pos != std::string::npos && pos + 1 < text.size()) {
    const size_t end = text.find('\n', pos + 1);
    if (end == std::string::npos) break;
    int scene = 0, im = 0;
    if (std::sscanf(text.c_str() + pos + 1, "%d,%d,", &scene, &im) == 2) done.insert({scene, im});
    pos = end;
  }
  return done;
}

std::string Percent(double v) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.1f %%", 100.0 * v);
  return buffer;
}

std::string Fixed(double v, int digits = 1) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

PoseEstimate ToEstimate(int scene_id, int im_id, const Detection& d, double time_s) {
  PoseEstimate e;
  e.scene_id = scene_id;
  e.im_id = im_id;
  e.obj_id = d.obj_id;
  e.score = d.score;
  e.cam_from_model = d.cam_from_model;
  e.time_s = time_s;
  e.score_parts = ScoreParts(d);
  return e;
}

struct ImageJob {
  int scene_id = 0;
  int im_id = 0;
  std::vector<Target> targets;
};

// Rows of a target whose image could not be evaluated: undetected, with the reason.
std::vector<TargetRecord> FailedRows(const ImageJob& job, const EvalModelSet& models,
                                     const std::string& message) {
  std::vector<TargetRecord> rows;
  for (const Target& t : job.targets) {
    const EvalModel* m = models.Find(t.obj_id);
    if (!m) continue;
    for (int k = 0; k < t.inst_count; ++k) {
      TargetRecord r;
      r.scene_id = t.scene_id;
      r.im_id = t.im_id;
      r.obj_id = t.obj_id;
      r.instance = k;
      r.diameter = m->diameter();
      r.symmetric = m->symmetric();
      r.failure = message.empty() ? "failed" : message;
      rows.push_back(r);
    }
  }
  return rows;
}

// The scenes of a split, read once each (a scene that cannot be read fails its images).
class SceneCache {
 public:
  explicit SceneCache(const BopDataset& dataset) : dataset_(dataset) {}
  const SceneData& Get(int scene_id) {
    auto it = scenes_.find(scene_id);
    if (it == scenes_.end()) {
      it = scenes_.emplace(scene_id, dataset_.ReadScene(scene_id)).first;
    }
    return it->second;
  }

 private:
  const BopDataset& dataset_;
  std::map<int, SceneData> scenes_;
};

struct ImageResult {
  std::vector<PoseEstimate> estimates;
  ImageEvaluation evaluation;
  std::vector<MissRecord> misses;  // explain only
  ImageRecord record;
  std::string failure;
};

ImageResult RunImage(const ImageJob& job, const BopDataset& dataset, SceneCache& scenes,
                     const Detector& detector, const EvalModelSet& models,
                     const EvalOptions& eval_options, const MissOptions* explain) {
  ImageResult r;
  r.record.scene_id = job.scene_id;
  r.record.im_id = job.im_id;
  for (const Target& t : job.targets)
    if (models.Find(t.obj_id)) r.record.targets += t.inst_count;
  try {
    Timer timer;
    const SceneData& scene = scenes.Get(job.scene_id);
    const RgbdFrame frame = dataset.LoadFrame(job.scene_id, job.im_id, scene);
    CASCADE_INPUT_CHECK(frame.HasDepth(), frame.name << ": no depth image (the detector needs "
                                                        "depth; the split has no depth/ folder)");
    r.record.load_ms = timer.ElapsedMs();
    const DetectionOutput out = detector.Detect(frame);
    const StageStats& s = out.stats;
    for (const Detection& d : out.detections)
      r.estimates.push_back(ToEstimate(job.scene_id, job.im_id, d, s.total_ms / 1000.0));
    timer.Restart();
    static const std::vector<GtInstance> kNoGt;
    static const std::vector<GtInfo> kNoInfo;
    const auto gt = scene.gt.find(job.im_id);
    const auto info = scene.gt_info.find(job.im_id);
    r.evaluation = EvaluateImage(job.targets, gt == scene.gt.end() ? kNoGt : gt->second,
                                 info == scene.gt_info.end() ? kNoInfo : info->second, r.estimates,
                                 frame.depth, frame.camera, models, eval_options);
    if (explain) {
      std::vector<CandidatePose> candidates;
      candidates.reserve(out.verified.size());
      for (const VerifiedPose& v : out.verified)
        candidates.push_back({v.obj_id, v.verify_score, v.cam_from_model});
      const double km = eval_options.km_highlight;
      for (const TargetRecord& t : r.evaluation.targets) {
        if (t.pose_error < km * t.diameter || t.gt_index < 0) continue;
        const EvalModel* model = models.Find(t.obj_id);
        if (!model || gt == scene.gt.end() || t.gt_index >= static_cast<int>(gt->second.size()))
          continue;
        r.misses.push_back(
            {t.scene_id, t.im_id, t.obj_id, t.gt_index, t.visib_fract,
             ExplainMiss(*model, gt->second[t.gt_index].cam_from_model, candidates, *explain)});
      }
    }
    ImageRecord& rec = r.record;
    rec.detections = r.evaluation.detections;
    rec.true_positives = r.evaluation.true_positives;
    rec.false_positives = r.evaluation.false_positives;
    rec.scales = s.scales;
    rec.windows = s.windows;
    rec.after_prefilter = s.after_prefilter;
    rec.after_depth_gate = s.after_depth_gate;
    rec.candidates = s.candidates;
    rec.verified = s.verified;
    rec.after_nms = s.after_nms;
    rec.features_ms = s.features_ms;
    rec.prefilter_ms = s.prefilter_ms;
    rec.hashing_ms = s.hashing_ms;
    rec.verify_ms = s.verify_ms;
    rec.nms_ms = s.nms_ms;
    rec.refine_ms = s.refine_ms;
    rec.detect_ms = s.total_ms;
    rec.eval_ms = timer.ElapsedMs();
  } catch (const std::exception& e) {
    r.failure = e.what();
    r.estimates.clear();
    r.evaluation = ImageEvaluation();
    r.evaluation.targets = FailedRows(job, models, r.failure);
    ImageRecord failed;
    failed.scene_id = job.scene_id;
    failed.im_id = job.im_id;
    failed.ok = false;
    failed.targets = r.record.targets;
    r.record = failed;
  }
  return r;
}

std::string JoinIds(const std::vector<int>& ids) {
  std::string s;
  for (int id : ids) {
    if (!s.empty()) s += ',';
    s += std::to_string(id);
  }
  return s;
}

// ---------------------------------------------------------------------------------------
// Step 1: the objects

struct ObjectChoice {
  std::vector<int> db_ids;   // every object of the DB, in DB order
  std::vector<int> objects;  // the evaluated ones
};

// The requested objects (each must be in the DB and have a model), else every DB object.
ObjectChoice ChooseObjects(const BatchOptions& options, const TemplateDb& db,
                           const std::vector<ObjectModel>& models) {
  ObjectChoice c;
  for (const ObjectEntry& o : db.objects) c.db_ids.push_back(o.obj_id);
  c.objects = options.objects.empty() ? c.db_ids : options.objects;
  for (int id : c.objects)
    CASCADE_INPUT_CHECK(std::find(c.db_ids.begin(), c.db_ids.end(), id) != c.db_ids.end(),
                        "--objects: object " << id << " is not in the template DB "
                                             << options.templates_name << " (it has "
                                             << JoinIds(c.db_ids) << ")");
  for (int id : c.objects) {
    bool found = false;
    for (const ObjectModel& m : models) found = found || m.id == id;
    CASCADE_INPUT_CHECK(found, "eval: no model of object " << id << " (give --models DIR)");
  }
  return c;
}

// ---------------------------------------------------------------------------------------
// Step 2: the images

struct ImagePlan {
  std::string targets_name;    // the targets file, for messages and the report
  std::vector<ImageJob> jobs;  // scene, image order
};

// The targets of `objects` in the chosen scenes, grouped by image.
ImagePlan PlanImages(const BatchOptions& options, const BopDataset& dataset,
                     const std::vector<int>& objects) {
  ImagePlan plan;
  const std::vector<Target> all_targets = dataset.ReadTargets(options.targets);
  plan.targets_name = options.targets ? options.targets->string()
                                      : (options.dataset / "test_targets_bop19.json").string();
  std::set<int> target_scenes;
  for (const Target& t : all_targets) target_scenes.insert(t.scene_id);
  for (int s : options.scenes)
    CASCADE_INPUT_CHECK(target_scenes.count(s),
                        "--scenes: scene " << s << " has no targets in " << plan.targets_name
                                           << " (folder " << dataset.SceneDir(s).string() << ")");
  std::map<ImageKey, ImageJob> jobs_by_key;
  for (const Target& t : all_targets) {
    if (!options.scenes.empty() &&
        std::find(options.scenes.begin(), options.scenes.end(), t.scene_id) == options.scenes.end())
      continue;
    if (std::find(objects.begin(), objects.end(), t.obj_id) == objects.end()) continue;
    ImageJob& job = jobs_by_key[{t.scene_id, t.im_id}];
    job.scene_id = t.scene_id;
    job.im_id = t.im_id;
    job.targets.push_back(t);
  }
  CASCADE_INPUT_CHECK(!jobs_by_key.empty(), plan.targets_name << ": no targets of objects "
                                                              << JoinIds(objects)
                                                              << " in the chosen scenes");
  for (auto& [key, job] : jobs_by_key) plan.jobs.push_back(std::move(job));
  return plan;
}

// ---------------------------------------------------------------------------------------
// Step 3: the outputs

// Creates the output folder and sets the output paths of `summary`. With `resume` cuts the
// per-image files back to the done images and returns those; otherwise removes the files.
std::set<ImageKey> PrepareOutputs(const BatchOptions& options, BatchSummary* summary) {
  std::error_code ec;
  fs::create_directories(options.out, ec);
  CASCADE_INPUT_CHECK(fs::is_directory(options.out, ec),
                      options.out.string() << ": cannot create the output folder");
  summary->results_csv = options.out / ResultsFileName(options);
  summary->errors_csv = options.out / "errors.csv";
  summary->timing_csv = options.out / "timing.csv";
  summary->recognition_csv = options.out / "recognition.csv";
  summary->recognition_md = options.out / "recognition.md";
  summary->plot_png = options.out / "recognition_vs_km.png";
  summary->report_md = options.out / "report.md";
  summary->detections_csv = options.out / "detections.csv";
  summary->precision_recall_png = options.out / "precision_recall.png";
  summary->misses_csv = options.out / "misses.csv";

  // Temporaries of whole-file writes that an earlier run was killed in (never under a final
  // name) are removed.
  for (const fs::directory_entry& e : fs::directory_iterator(options.out, ec))
    if (e.is_regular_file(ec) && e.path().filename().string().find(".tmp.") != std::string::npos)
      fs::remove(e.path(), ec);

  // misses.csv belongs to one run with explain (which refuses resume).
  fs::remove(summary->misses_csv, ec);
  std::set<ImageKey> done;
  const fs::path* files[] = {&summary->results_csv, &summary->errors_csv, &summary->timing_csv,
                             &summary->detections_csv};
  if (options.resume && fs::exists(summary->timing_csv, ec)) {
    done = DoneImages(summary->timing_csv);
    // A folder written before detections.csv existed: its images' detections are not judged
    // there, so the precision-recall curve would undercount; it is not drawn.
    summary->precision_recall_complete = done.empty() || fs::exists(summary->detections_csv, ec);
    for (const fs::path* p : files) CutToDoneImages(*p, done);
  } else {
    for (const fs::path* p : files) fs::remove(*p, ec);
  }
  return done;
}

// The models of the evaluated objects, and their display names (BOP's obj_NNNNNN left out).
std::vector<ObjectModel> EvaluatedModels(const std::vector<ObjectModel>& models,
                                         const std::vector<int>& objects) {
  std::vector<ObjectModel> chosen;
  for (const ObjectModel& m : models)
    if (std::find(objects.begin(), objects.end(), m.id) != objects.end()) chosen.push_back(m);
  return chosen;
}

std::map<int, std::string> DisplayNames(const std::vector<ObjectModel>& models) {
  std::map<int, std::string> names;
  for (const ObjectModel& m : models)
    if (!m.name.empty() && m.name.rfind("obj_", 0) != 0) names[m.id] = m.name;
  return names;
}

// What running an image needs: the split, its scenes (read once) and the evaluated objects.
struct ImageRunner {
  const BopDataset& dataset;
  SceneCache& scenes;
  const EvalModelSet& models;
  const MissOptions* explain = nullptr;  // explain misses (BatchOptions::explain)

  ImageResult Run(const ImageJob& job, const Detector& detector, const EvalOptions& eval) const {
    return RunImage(job, dataset, scenes, detector, models, eval, explain);
  }
};

// The report's table of why targets were missed (explain), empty without it.
std::string MissesSection(const BatchSummary& summary, const std::map<int, std::string>& names) {
  if (summary.misses_csv.empty() || !fs::exists(summary.misses_csv)) return "";
  std::string md =
      "\n## Why targets were missed\n\nEach target not found at the highlighted k_m, judged "
      "from its image's verified candidates at their initial poses (before the NMS): within 0.25 "
      "x diameter of it and turned less than 15 degrees from it (modulo its symmetries) is a "
      "right one ([misses.csv](misses.csv)).\n\n| object |";
  for (int c = 0; c < kNumMissCauses; ++c) md += " " + ToString(static_cast<MissCause>(c)) + " |";
  md += "\n|---|";
  for (int c = 0; c < kNumMissCauses; ++c) md += "---:|";
  md += "\n";
  std::array<int, kNumMissCauses> total{};
  for (const auto& [obj, counts] : summary.misses) {
    const auto name = names.find(obj);
    md += "| " + (name != names.end() ? name->second : "obj " + std::to_string(obj)) + " |";
    for (int c = 0; c < kNumMissCauses; ++c) {
      md += " " + std::to_string(counts[c]) + " |";
      total[c] += counts[c];
    }
    md += "\n";
  }
  md += "| **all** |";
  for (int c = 0; c < kNumMissCauses; ++c) md += " **" + std::to_string(total[c]) + "** |";
  return md + "\n";
}

// Correct (pose error below km x diameter) and total target instances.
struct RecallCount {
  int correct = 0;
  int instances = 0;

  void Add(const std::vector<TargetRecord>& rows, double km) {
    for (const TargetRecord& r : rows) {
      ++instances;
      correct += r.detected && r.pose_error < km * r.diameter;
    }
  }
};

// ---------------------------------------------------------------------------------------
// Step 4: the images of this run

// Runs the images not in `done` (at most options.max_images), appending each one's rows to the
// output files; shows the running recall at the highlighted k_m over the images done so far
// (resumed included). Counts the images run and skipped into `summary`.
void RunImages(const BatchOptions& options, const std::vector<ImageJob>& jobs,
               const std::set<ImageKey>& done, const ImageRunner& runner, const Detector& detector,
               BatchSummary* summary) {
  const double km = options.eval.km_highlight;
  RecallCount recall;
  std::error_code ec;
  if (!done.empty() && fs::exists(summary->errors_csv, ec))
    recall.Add(ReadErrorsCsv(summary->errors_csv), km);

  std::vector<const ImageJob*> todo;
  for (const ImageJob& job : jobs) {
    if (done.count({job.scene_id, job.im_id})) {
      ++summary->images_skipped;
      continue;
    }
    todo.push_back(&job);
  }
  if (options.max_images > 0 && static_cast<int>(todo.size()) > options.max_images)
    todo.resize(options.max_images);

  ProgressBar bar("eval", todo.size(), options.progress);
  for (const ImageJob* job : todo) {
    const ImageResult r = runner.Run(*job, detector, options.eval);
    AppendResultsCsv(summary->results_csv, r.estimates);
    AppendErrorsCsv(summary->errors_csv, r.evaluation.targets, options.eval.vsd_taus);
    AppendScoredCsv(summary->detections_csv, r.evaluation.scored);
    AppendTimingCsv(summary->timing_csv, {r.record});
    if (runner.explain) {
      AppendMissesCsv(summary->misses_csv, r.misses);
      for (const MissRecord& m : r.misses) {
        auto [it, fresh] = summary->misses.try_emplace(m.obj_id);
        if (fresh) it->second.fill(0);
        ++it->second[static_cast<int>(m.cause)];
      }
    }
    ++summary->images_run;
    recall.Add(r.evaluation.targets, km);
    char suffix[96];
    std::snprintf(
        suffix, sizeof(suffix), "recall@%.2f %s (%d/%d)", km,
        Percent(recall.instances ? double(recall.correct) / recall.instances : 0.0).c_str(),
        recall.correct, recall.instances);
    bar.SetSuffix(suffix);
    bar.Advance();
  }
  bar.Finish();
}

// ---------------------------------------------------------------------------------------
// Step 5: aggregates over every image in the files (this run and the resumed ones)

struct Aggregates {
  std::vector<TargetRecord> rows;       // every target instance of errors.csv
  std::vector<ScoredDetection> scored;  // every detection of detections.csv
  int ok_images = 0;
  double n_ok = 1;    // max(1, ok_images), the divisor of the means
  ImageRecord total;  // times and window counts summed over the images that did not fail
};

Aggregates AggregateOutputs(const EvalOptions& eval, BatchSummary* summary) {
  Aggregates a;
  std::vector<ImageRecord> images;
  std::error_code ec;
  if (fs::exists(summary->errors_csv, ec)) a.rows = ReadErrorsCsv(summary->errors_csv);
  if (fs::exists(summary->timing_csv, ec)) images = ReadTimingCsv(summary->timing_csv);
  if (fs::exists(summary->detections_csv, ec)) a.scored = ReadScoredCsv(summary->detections_csv);
  summary->images = static_cast<int>(images.size());
  for (const TargetRecord& r : a.rows)
    if (!r.failure.empty()) {
      summary->first_failure = r.failure;
      break;
    }
  summary->recognition = ComputeRecognition(a.rows, eval.km);
  summary->bop = ComputeBopScores(a.rows, eval);
  ImageRecord& sum = a.total;
  for (const ImageRecord& im : images) {
    if (!im.ok) {
      ++summary->images_failed;
      continue;
    }
    ++a.ok_images;
    summary->detections += im.detections;
    summary->true_positives += im.true_positives;
    summary->false_positives += im.false_positives;
    sum.load_ms += im.load_ms;
    sum.features_ms += im.features_ms;
    sum.prefilter_ms += im.prefilter_ms;
    sum.hashing_ms += im.hashing_ms;
    sum.verify_ms += im.verify_ms;
    sum.nms_ms += im.nms_ms;
    sum.refine_ms += im.refine_ms;
    sum.detect_ms += im.detect_ms;
    sum.eval_ms += im.eval_ms;
    sum.windows += im.windows;
    sum.after_prefilter += im.after_prefilter;
    sum.after_depth_gate += im.after_depth_gate;
  }
  a.n_ok = std::max(1, a.ok_images);
  summary->precision = summary->detections
                           ? static_cast<double>(summary->true_positives) / summary->detections
                           : std::numeric_limits<double>::quiet_NaN();
  summary->false_positives_per_image = summary->false_positives / a.n_ok;
  summary->mean_detect_ms = sum.detect_ms / a.n_ok;
  return a;
}

// ---------------------------------------------------------------------------------------
// Step 6: recall and time against the number of loaded objects

// What the study varies from: the DB, the models and the detector options of the run.
struct StudySetup {
  std::shared_ptr<const TemplateDb> db;
  const std::vector<ObjectModel>& models;
  const DetectorOptions& detector_options;
};

struct LoadedObjectsRow {
  BatchSummary::LoadedObjects entry;
  size_t templates = 0;  // of the loaded objects
  int targets = 0;       // target instances evaluated
};

// One count of the study: the detector with the templates of `loaded` enabled, on the first
// images (options.loaded_objects_max_images) that have targets of those objects.
LoadedObjectsRow RunLoadedObjects(const BatchOptions& options, const StudySetup& setup,
                                  const std::vector<int>& loaded, const std::vector<ImageJob>& jobs,
                                  const ImageRunner& runner) {
  const double km = options.eval.km_highlight;
  EvalOptions quick = options.eval;
  quick.compute_vsd = false;
  DetectorOptions o = setup.detector_options;
  o.objects = loaded;
  Detector study(setup.db, setup.models, o);
  if (!options.pyramids.empty()) study.SetPyramids(options.pyramids);
  LoadedObjectsRow row;
  for (const Template& t : setup.db->templates)
    row.templates += std::find(loaded.begin(), loaded.end(), t.obj_id) != loaded.end();
  std::vector<ImageJob> study_jobs;
  for (const ImageJob& job : jobs) {
    ImageJob j = job;
    j.targets.clear();
    for (const Target& t : job.targets)
      if (std::find(loaded.begin(), loaded.end(), t.obj_id) != loaded.end()) j.targets.push_back(t);
    if (j.targets.empty()) continue;
    study_jobs.push_back(std::move(j));
    if (options.loaded_objects_max_images > 0 &&
        static_cast<int>(study_jobs.size()) >= options.loaded_objects_max_images)
      break;
  }
  BatchSummary::LoadedObjects& entry = row.entry;
  entry.count = static_cast<int>(loaded.size());
  int hits = 0;
  double ms = 0;
  ProgressBar bar("loaded " + std::to_string(entry.count), study_jobs.size(), options.progress);
  for (const ImageJob& job : study_jobs) {
    const ImageResult r = runner.Run(job, study, quick);
    bar.Advance();
    if (!r.failure.empty()) continue;
    ++entry.images;
    ms += r.record.detect_ms;
    for (const TargetRecord& t : r.evaluation.targets) {
      ++row.targets;
      hits += t.detected && t.pose_error < km * t.diameter;
    }
  }
  bar.Finish();
  entry.recall = row.targets ? static_cast<double>(hits) / row.targets : 0.0;
  entry.mean_ms = entry.images ? ms / entry.images : 0.0;
  return row;
}

// Enables the first N objects of the DB (evaluated objects first) for each N of
// options.loaded_objects and writes loaded_objects.csv.
std::vector<BatchSummary::LoadedObjects> RunLoadedObjectsStudy(const BatchOptions& options,
                                                               const StudySetup& setup,
                                                               const ObjectChoice& choice,
                                                               const std::vector<ImageJob>& jobs,
                                                               const ImageRunner& runner) {
  std::vector<int> order = choice.objects;
  for (int id : choice.db_ids)
    if (std::find(order.begin(), order.end(), id) == order.end()) order.push_back(id);
  std::set<int> counts;
  for (int c : options.loaded_objects) {
    CASCADE_INPUT_CHECK(c >= 1, "--loaded-objects: counts must be >= 1, got " << c);
    counts.insert(std::min<int>(c, order.size()));
  }
  std::vector<BatchSummary::LoadedObjects> entries;
  std::string csv = "loaded_objects,templates,images,targets,recall,mean_detect_ms\n";
  std::vector<ScalingPoint> points;
  for (int c : counts) {
    const std::vector<int> loaded(order.begin(), order.begin() + c);
    const LoadedObjectsRow row = RunLoadedObjects(options, setup, loaded, jobs, runner);
    const BatchSummary::LoadedObjects& entry = row.entry;
    entries.push_back(entry);
    csv += std::to_string(c) + "," + std::to_string(row.templates) + "," +
           std::to_string(entry.images) + "," + std::to_string(row.targets) + "," +
           Fixed(100.0 * entry.recall, 2) + "," + Fixed(entry.mean_ms, 1) + "\n";
    points.push_back({c, row.templates, entry.mean_ms, entry.recall});
  }
  WriteTextAtomic(options.out / "loaded_objects.csv", csv);
  WriteImage(options.out / "scaling.png", DrawScalingPlot(points, options.eval.km_highlight));
  return entries;
}

// ---------------------------------------------------------------------------------------
// Step 7: tables, plot and report

// recognition.csv, recognition.md and the plot; returns the Markdown table for the report.
std::string WriteRecognitionTables(const BatchSummary& summary, double km,
                                   const std::map<int, std::string>& names) {
  WriteRecognitionCsv(summary.recognition_csv, summary.recognition);
  const std::string table_md = RecognitionMarkdown(summary.recognition, km, names);
  WriteTextAtomic(summary.recognition_md,
                  "# Recognition rate [%] vs k_m\n\nCorrect when the pose "
                  "error (ADD, or ADI "
                  "for symmetric objects) is below k_m x diameter; k_m = " +
                      Fixed(km, 2) + " is the paper's Table I.\n\n" + table_md);
  WriteImage(summary.plot_png, DrawRecognitionPlot(summary.recognition, names));
  return table_md;
}

// What the report shows besides the summary.
struct ReportInput {
  const BatchOptions& options;
  const DetectorOptions& detector_options;
  const TemplateDb& db;
  const std::vector<int>& objects;
  const std::string& targets_name;
  const Aggregates& aggregates;
  const std::string& table_md;  // the recognition table
};

// The report's sections: set-up, recognition, BOP recalls and false detections.
std::string ReportHead(const ReportInput& in, const BatchSummary& summary) {
  const BatchOptions& options = in.options;
  const double km = options.eval.km_highlight;
  std::string md = "# Evaluation report\n\n";
  md += std::string("- dataset: `") + options.dataset.filename().string() + "`, split `" +
        options.split + "`, targets `" + fs::path(in.targets_name).filename().string() + "`\n";
  md += std::string("- templates: `") + options.templates_name + "` (" +
        std::to_string(in.db.templates.size()) + " templates of " +
        std::to_string(in.db.objects.size()) + " objects); evaluated objects " +
        JoinIds(in.objects) + "; refinement `" + ToString(in.detector_options.refine) + "`\n";
  // How many images an interrupted run had done is left to the console: a resumed run's report
  // is the uninterrupted run's.
  md += std::string("- images: ") + std::to_string(summary.images) + " (" +
        std::to_string(summary.images_failed) +
        " failed), target instances: " + std::to_string(in.aggregates.rows.size()) + "\n\n";
  md += std::string("## Recognition rate (paper Table I: k_m = ") + Fixed(km, 2) + ")\n\n" +
        in.table_md + "\n![recognition rate vs k_m](recognition_vs_km.png)\n\n";
  md += std::string(
            "## BOP'19 pose-error recalls\n\n| VSD | MSSD | MSPD | AR "
            "|\n|---:|---:|---:|---:|\n| ") +
        Percent(summary.bop.recall_vsd) + " | " + Percent(summary.bop.recall_mssd) + " | " +
        Percent(summary.bop.recall_mspd) + " | " + Percent(summary.bop.ar) + " |\n\n";
  md += std::string("VSD: tau ") + Fixed(options.eval.vsd_taus.front(), 0) + ".." +
        Fixed(options.eval.vsd_taus.back(), 0) + " mm, delta " + Fixed(options.eval.vsd_delta, 0) +
        " mm; MSSD thresholds x diameter, MSPD thresholds x image width / 640 "
        "px.\n\n";
  const DetectorOptions& d = in.detector_options;
  const bool final_score = d.final_verify.enabled && d.refine != RefineMode::kNone;
  md += std::string(final_score ? "## False detections (final score threshold "
                                : "## False detections (score threshold ") +
        Fixed(final_score ? d.final_verify.min_score : d.min_score, 2) +
        ")\n\n| detections | true positives | false positives | precision | FP "
        "per image "
        "|\n|---:|---:|---:|---:|---:|\n| " +
        std::to_string(summary.detections) + " | " + std::to_string(summary.true_positives) +
        " | " + std::to_string(summary.false_positives) + " | " + Percent(summary.precision) +
        " | " + Fixed(summary.false_positives_per_image, 2) + " |\n\n";
  md += std::string("A detection is a false positive unless it lies within ") +
        Fixed(options.eval.false_positive_km, 2) +
        " x diameter (pose error) of an instance of its object not already "
        "taken by a "
        "better-scoring detection.\n\n" +
        (summary.precision_recall_complete
             ? std::string("![precision vs recall](precision_recall.png)\n\n")
             : std::string("No precision-recall curve: resumed from a run without "
                           "detections.csv.\n\n"));
  return md;
}

// The report's sections: times, the loaded-objects study and the files.
std::string ReportTail(const ReportInput& in, const BatchSummary& summary) {
  const double km = in.options.eval.km_highlight;
  const ImageRecord& mean = in.aggregates.total;
  const double n_ok = in.aggregates.n_ok;
  std::string md = std::string("## Time per image (mean over ") +
                   std::to_string(in.aggregates.ok_images) +
                   " images, ms)\n\n| load | features | prefilter | hashing | verify | "
                   "nms | refine | "
                   "detect total | eval "
                   "|\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n| " +
                   Fixed(mean.load_ms / n_ok) + " | " + Fixed(mean.features_ms / n_ok) + " | " +
                   Fixed(mean.prefilter_ms / n_ok) + " | " + Fixed(mean.hashing_ms / n_ok) + " | " +
                   Fixed(mean.verify_ms / n_ok) + " | " + Fixed(mean.nms_ms / n_ok) + " | " +
                   Fixed(mean.refine_ms / n_ok) + " | " + Fixed(mean.detect_ms / n_ok) + " | " +
                   Fixed(mean.eval_ms / n_ok) + " |\n\n";
  if (mean.windows > 0)
    md += std::string("Pre-filter rejected ") +
          Percent(1.0 - static_cast<double>(mean.after_prefilter) / mean.windows) +
          " of the windows; " + Percent(static_cast<double>(mean.after_depth_gate) / mean.windows) +
          " voted after the depth gate.\n\n";
  if (!summary.loaded_objects.empty()) {
    md +=
        "## Recall vs number of loaded objects (paper Fig. 6 bottom)\n\n| "
        "objects loaded | "
        "images | recall at k_m = " +
        Fixed(km, 2) + " | time per frame [ms] |\n|---:|---:|---:|---:|\n";
    for (const auto& e : summary.loaded_objects)
      md += std::string("| ") + std::to_string(e.count) + " | " + std::to_string(e.images) + " | " +
            Percent(e.recall) + " | " + Fixed(e.mean_ms) + " |\n";
    md +=
        "\n![time and recall vs objects loaded](scaling.png)\n\nSee "
        "[loaded_objects.csv](loaded_objects.csv).\n\n";
  }
  md += "## Files\n\n";
  md += std::string("- [") + summary.results_csv.filename().string() + "](" +
        summary.results_csv.filename().string() + "): every detection, BOP results format\n";
  md +=
      "- [errors.csv](errors.csv): per target instance: ADD/ADI, rotation "
      "and translation "
      "errors, MSSD, MSPD, VSD, visib_fract, detected, failure\n";
  md +=
      "- [recognition.csv](recognition.csv), "
      "[recognition.md](recognition.md): recognition "
      "rate per object and k_m\n";
  md += "- [recognition_vs_km.png](recognition_vs_km.png): the plot above\n";
  md +=
      "- [detections.csv](detections.csv), [precision_recall.png](precision_recall.png): every "
      "detection's score and whether it is true, and the precision-recall curve of the score\n";
  md +=
      "- [timing.csv](timing.csv): per image, stage counts and times, "
      "detections, false "
      "positives\n";
  return md;
}

// Throws InputError for bad options, a missing DB or a missing dataset or split folder.
void CheckInputs(const BatchOptions& options, const TemplateDb* db) {
  options.eval.Check();
  CASCADE_INPUT_CHECK(db != nullptr, "eval: no template DB");
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(options.dataset, ec), options.dataset.string()
                                                                 << ": dataset folder not found");
}

}  // namespace

BatchSummary RunBatchEvaluation(const BatchOptions& options, std::shared_ptr<const TemplateDb> db,
                                std::vector<ObjectModel> models,
                                const DetectorOptions& detector_options) {
  CheckInputs(options, db.get());
  const BopDataset dataset(options.dataset, options.split);
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(options.dataset / options.split, ec),
                      (options.dataset / options.split).string()
                          << ": split folder not found (--split " << options.split << ")");
  CASCADE_INPUT_CHECK(!options.out.empty(), "eval: give an output folder (--out DIR)");
  CASCADE_INPUT_CHECK(options.max_images >= 0, "--max-images must be >= 0");

  const ObjectChoice choice = ChooseObjects(options, *db, models);
  const ImagePlan plan = PlanImages(options, dataset, choice.objects);
  BatchSummary summary;
  const std::set<ImageKey> done = PrepareOutputs(options, &summary);

  // Detector and evaluation models.
  CASCADE_INPUT_CHECK(!(options.explain && options.resume),
                      "eval: --explain runs every image; it cannot be combined with --resume");
  DetectorOptions det_options = detector_options;
  det_options.objects = choice.objects;
  det_options.keep_verified = options.explain;
  MissOptions miss_options;
  miss_options.min_score = detector_options.min_score;
  const std::vector<ObjectModel> eval_models = EvaluatedModels(models, choice.objects);
  const EvalModelSet eval_set(eval_models, options.eval);
  const std::map<int, std::string> names = DisplayNames(eval_models);
  Detector detector(db, models, det_options);
  if (!options.pyramids.empty()) detector.SetPyramids(options.pyramids);

  SceneCache scenes(dataset);
  const ImageRunner runner{dataset, scenes, eval_set, options.explain ? &miss_options : nullptr};
  RunImages(options, plan.jobs, done, runner, detector, &summary);
  const Aggregates aggregates = AggregateOutputs(options.eval, &summary);
  if (!options.loaded_objects.empty()) {
    ImageRunner study_runner = runner;
    study_runner.explain = nullptr;  // the study counts recall and time only
    summary.loaded_objects = RunLoadedObjectsStudy(options, {db, models, detector_options}, choice,
                                                   plan.jobs, study_runner);
  }

  const std::string table_md = WriteRecognitionTables(summary, options.eval.km_highlight, names);
  const bool final_score =
      detector_options.final_verify.enabled && detector_options.refine != RefineMode::kNone;
  WriteImage(
      summary.precision_recall_png,
      DrawPrecisionRecallPlot(
          PrecisionRecall(aggregates.scored, static_cast<int>(aggregates.rows.size())),
          final_score ? detector_options.final_verify.min_score : detector_options.min_score));
  const ReportInput report{options,           detector_options, *db,     choice.objects,
                           plan.targets_name, aggregates,       table_md};
  WriteTextAtomic(summary.report_md, ReportHead(report, summary) + ReportTail(report, summary) +
                                         MissesSection(summary, names));
  return summary;
}

}  // namespace cascade
