// Reading and writing everything that crosses the file system: meshes (assimp), BOP
// datasets, frame folders, BOP results CSV and detections JSON.
//
// Every reader throws InputError with a message that names the file and, where there is one,
// the field, and says what was expected. Nothing here crashes on bad input.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/mesh.h"
#include "core/object_model.h"
#include "core/rigid3.h"

namespace cascade {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------
// Meshes

// Loads PLY (ASCII or binary; vertex colours and normals kept), OBJ or STL through assimp.
// Units are kept as stored (BOP models are in mm). Vertices are not merged or reordered, so
// counts match the file; normals are computed when the file has none. Throws InputError for
// a missing, unreadable or empty mesh. (PLY files are checked structurally before assimp
// reads them; OBJ is read directly, since assimp would give every face corner its own
// vertex. STL stores three vertices per facet, so an STL mesh has 3 x facets vertices.)
Mesh LoadMesh(const fs::path& path);

// The largest mesh LoadMesh reads (a few GB in memory with assimp's copy, within 24 GB).
inline constexpr long long kMaxMeshVertices = 50'000'000;
inline constexpr long long kMaxMeshFaces = 100'000'000;

// Writes a binary little-endian PLY with vertex normals (when present), vertex colours as
// uchar red/green/blue (when present) and triangle faces. Written to a temporary file and
// renamed.
void WritePly(const fs::path& path, const Mesh& mesh);

// ---------------------------------------------------------------------------------------
// BOP models

// One entry of models_info.json.
struct ModelInfo {
  int id = 0;
  double diameter = 0.0;                           // mm
  Eigen::Vector3d min = Eigen::Vector3d::Zero();   // min_x, min_y, min_z
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // size_x, size_y, size_z
  std::vector<Rigid3d> symmetries_discrete;        // 4x4 row-major, flattened, t in mm
  std::vector<ContinuousSymmetry> symmetries_continuous;
};

std::map<int, ModelInfo> ReadModelsInfo(const fs::path& path);
void WriteModelsInfo(const fs::path& path, const std::map<int, ModelInfo>& info);

// Loads obj_NNNNNN.ply of `ids` (all in models_info.json when empty) from a BOP models
// folder, with the symmetries of models_info.json, and computes their geometry. The
// diameter is computed from the mesh (exact) and must agree with models_info.json.
std::vector<ObjectModel> LoadObjectModels(const fs::path& models_dir,
                                          const std::vector<int>& ids = {});

// The file name BOP uses for object `id` (obj_000001.ply).
std::string ModelFileName(int id);

// ---------------------------------------------------------------------------------------
// BOP scenes

struct GtInstance {
  int obj_id = 0;
  Rigid3d cam_from_model;
};

// One entry of scene_gt_info.json.
struct GtInfo {
  cv::Rect bbox_obj;  // x, y, w, h; -1s when unknown
  cv::Rect bbox_visib;
  int px_count_all = 0;
  int px_count_valid = 0;
  int px_count_visib = 0;
  double visib_fract = 0.0;
};

struct SceneData {
  int scene_id = 0;
  std::map<int, Camera> cameras;               // im_id -> camera (scene_camera.json)
  std::map<int, std::vector<GtInstance>> gt;   // im_id -> instances (scene_gt.json)
  std::map<int, std::vector<GtInfo>> gt_info;  // im_id -> per instance (optional file)
};

// One entry of test_targets_bop19.json.
struct Target {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  int inst_count = 1;
};

class BopDataset {
 public:
  // root: the dataset folder (holding models/, camera.json and the split folders).
  BopDataset(fs::path root, std::string split = "test");

  const fs::path& root() const { return root_; }
  const std::string& split() const { return split_; }
  fs::path ModelsDir() const { return root_ / "models"; }
  fs::path SceneDir(int scene_id) const;

  // Scene ids present in the split folder, ascending.
  std::vector<int> SceneIds() const;
  SceneData ReadScene(int scene_id) const;
  // rgb/ (png or jpg) and, when present, depth/ (x depth_scale = mm); checked against the
  // image's camera. A missing depth folder leaves frame.depth empty.
  RgbdFrame LoadFrame(int scene_id, int im_id, const SceneData& scene) const;
  // mask_visib/IIIIII_GGGGGG.png of instance `gt_index` (CV_8U 0/255).
  cv::Mat LoadVisibleMask(int scene_id, int im_id, int gt_index) const;
  // test_targets_bop19.json under root (or `path` when given); when absent, every instance
  // of every image of the split (grouped per object and image).
  std::vector<Target> ReadTargets(const std::optional<fs::path>& path = std::nullopt) const;

 private:
  fs::path root_;
  std::string split_;
};

std::vector<Target> ReadTargets(const fs::path& path);

// Writers used by the synthesiser (JSON in BOP's layout; keys are image ids as strings).
void WriteSceneCamera(const fs::path& path, const std::map<int, Camera>& cameras);
void WriteSceneGt(const fs::path& path, const std::map<int, std::vector<GtInstance>>& gt);
void WriteSceneGtInfo(const fs::path& path, const std::map<int, std::vector<GtInfo>>& info);
void WriteTargets(const fs::path& path, const std::vector<Target>& targets);

// camera.json of a dataset or frame folder: {"cx","cy","fx","fy","width","height",
// "depth_scale"} (BOP dataset style) or {"cam_K": [9], "depth_scale", optional "width",
// "height"} (scene_camera style). Width and height may be missing in the latter, then they
// are 0 and must be filled from the images. depth_scale is 1 when absent. K is checked
// (Camera::Check) and a bad one throws InputError naming the file and cam_K.
Camera ReadCameraJson(const fs::path& path);
void WriteCameraJson(const fs::path& path, const Camera& camera);

// A pose file (cascade inspect --reference): {"R": [9 values, row-major], "t": [3 values, mm]},
// cam_from_model. R must be a rotation to 0.02 (Frobenius norm of R^T R - I; BOP files carry 8
// digits, LM-O about 3e-3 off) (it is then projected onto the nearest one).
Rigid3d ReadPoseJson(const fs::path& path);

// ---------------------------------------------------------------------------------------
// Frame folders (detect --rgbd DIR): rgb.png, depth.png, camera.json.

RgbdFrame ReadFrameFolder(const fs::path& dir);
void WriteFrameFolder(const fs::path& dir, const RgbdFrame& frame);

// Reads an image and checks it: throws InputError naming the file when it is missing,
// unreadable, or does not have `channels` channels and `depth` (CV_8U or CV_16U).
cv::Mat ReadImage(const fs::path& path, int channels, int cv_depth);
// Writes a PNG (to a temporary file, then renamed). Throws InputError when it cannot.
void WriteImage(const fs::path& path, const cv::Mat& image);

// ---------------------------------------------------------------------------------------
// BOP results CSV: scene_id,im_id,obj_id,score,R,t,time (R 9 values row-major and t 3 values
// in mm, space-separated; time per image in seconds, -1 when unknown).

struct PoseEstimate {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  double score = 0.0;
  Rigid3d cam_from_model;
  double time_s = -1.0;
  // The parts of the score (name, value), for eval's detections.csv; not in the BOP results CSV.
  std::vector<std::pair<std::string, double>> score_parts;
};

void WriteResultsCsv(const fs::path& path, const std::vector<PoseEstimate>& estimates);
// Appends rows (writing the header when the file is new) and flushes, for resumable runs.
void AppendResultsCsv(const fs::path& path, const std::vector<PoseEstimate>& estimates);
std::vector<PoseEstimate> ReadResultsCsv(const fs::path& path);

// ---------------------------------------------------------------------------------------
// Detections JSON (detect --out).

struct RefineRecord {
  double initial_score = 0.0;
  double final_score = 0.0;
  int generations = 0;
  std::string termination;
  // Several hypotheses per place: which one gave the detection (0 = the NMS winner) and how
  // many were refined (absent in older files: 0 and 1).
  int hypothesis = 0;
  int hypotheses_refined = 1;
};

struct DetectionRecord {
  int obj_id = 0;
  double score = 0.0;
  cv::Rect bbox;
  int template_id = -1;
  double scale = 1.0;
  Rigid3d cam_from_model;
  std::optional<RefineRecord> refine;
  // The parts of the score (e.g. the final verification's depth, silhouette, normals,
  // visible), in order; JSON "score_parts": {name: value}.
  std::vector<std::pair<std::string, double>> score_parts;
};

struct FrameDetections {
  std::string frame;
  std::vector<std::pair<std::string, double>> time_ms;    // stage -> ms, in stage order
  std::vector<std::pair<std::string, long long>> counts;  // stage -> count, in stage order
  std::vector<DetectionRecord> detections;
};

void WriteDetectionsJson(const fs::path& path, const FrameDetections& detections);
FrameDetections ReadDetectionsJson(const fs::path& path);

// Writes `text` to `path` through a temporary file and a rename.
void WriteTextAtomic(const fs::path& path, const std::string& text);

}  // namespace cascade
