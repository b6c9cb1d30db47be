// BOP dataset layout: cameras, ground truth, targets.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <system_error>
#include <tuple>

#include "core/errors.h"
#include "io/io.h"
#include "io/io_internal.h"

namespace cascade {

using io_internal::Json;
using io_internal::OrderedJson;

namespace {

std::string Pad6(int id) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%06d", id);
  return buffer;
}

// Validates K (and, when known, the size and depth scale) of a camera read from `where`.
void CheckCamera(const Camera& camera, const std::string& where) {
  Camera probe = camera;
  if (probe.width == 0 && probe.height == 0) probe.width = probe.height = 1;  // size unknown yet
  probe.Check(where);
}

// Reads a camera from one JSON object in either of the two styles of io.h.
Camera CameraFromJson(const Json& j, const std::string& where) {
  CASCADE_INPUT_CHECK(j.is_object(), where << ": expected a JSON object");
  Camera camera;
  if (io_internal::HasKey(j, "cam_K")) {
    const std::vector<double> k = io_internal::GetNumbers(j, "cam_K", where, 9);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) camera.K(r, c) = k[3 * r + c];
  } else {
    CASCADE_INPUT_CHECK(io_internal::HasKey(j, "fx"),
                        where << ": key 'cam_K' missing (or 'fx', 'fy', 'cx', 'cy')");
    camera.K << io_internal::GetNumber(j, "fx", where), 0, io_internal::GetNumber(j, "cx", where),
        0, io_internal::GetNumber(j, "fy", where), io_internal::GetNumber(j, "cy", where), 0, 0, 1;
  }
  const bool has_w = io_internal::HasKey(j, "width"), has_h = io_internal::HasKey(j, "height");
  CASCADE_INPUT_CHECK(has_w == has_h, where << ": key '" << (has_w ? "height" : "width")
                                            << "' missing (width and height go together)");
  if (has_w) {
    camera.width = io_internal::GetInt(j, "width", where);
    camera.height = io_internal::GetInt(j, "height", where);
    CASCADE_INPUT_CHECK(camera.width > 0 && camera.height > 0,
                        where << ": keys 'width' and 'height' must be positive (got "
                              << camera.width << "x" << camera.height << ")");
  }
  camera.depth_scale =
      io_internal::HasKey(j, "depth_scale") ? io_internal::GetNumber(j, "depth_scale", where) : 1.0;
  CheckCamera(camera, where);
  return camera;
}

OrderedJson CameraToJson(const Camera& camera) {
  OrderedJson j = OrderedJson::object();
  OrderedJson k = OrderedJson::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) k.push_back(camera.K(r, c));
  j["cam_K"] = k;
  j["depth_scale"] = camera.depth_scale;
  if (camera.width > 0 && camera.height > 0) {
    j["width"] = camera.width;
    j["height"] = camera.height;
  }
  return j;
}

OrderedJson RectToJson(const cv::Rect& r) {
  return OrderedJson::array({r.x, r.y, r.width, r.height});
}

cv::Rect RectFromJson(const Json& obj, const std::string& key, const std::string& where) {
  const std::vector<double> v = io_internal::GetNumbers(obj, key, where, 4);
  for (double x : v)
    CASCADE_INPUT_CHECK(x == std::floor(x),
                        where << ": key '" << key << "' must hold 4 integers x, y, w, h");
  return cv::Rect(static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]),
                  static_cast<int>(v[3]));
}

// The object of a scene file keyed by image id, in ascending id order.
std::vector<std::pair<int, const Json*>> ImageEntries(const Json& json, const fs::path& path) {
  CASCADE_INPUT_CHECK(json.is_object(), path.string()
                                            << ": expected a JSON object keyed by image id");
  std::vector<std::pair<int, const Json*>> out;
  for (auto it = json.begin(); it != json.end(); ++it)
    out.emplace_back(io_internal::ParseIdKey(it.key(), path.string()), &it.value());
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return out;
}

std::string ImageWhere(const fs::path& path, int im_id) {
  return path.string() + ": image " + std::to_string(im_id);
}

// A scene's colour images: rgb/, or gray/ where a set is greyscale only (BOP's ITODD).
fs::path ColorFolder(const fs::path& scene_dir) {
  std::error_code ec;
  if (!fs::is_directory(scene_dir / "rgb", ec) && fs::is_directory(scene_dir / "gray", ec))
    return scene_dir / "gray";
  return scene_dir / "rgb";
}

fs::path ImagePath(const fs::path& folder, int im_id) {
  std::error_code ec;
  const fs::path png = folder / (Pad6(im_id) + ".png");
  if (fs::exists(png, ec)) return png;
  const fs::path jpg = folder / (Pad6(im_id) + ".jpg");
  if (fs::exists(jpg, ec)) return jpg;
  return png;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Camera JSON

Camera ReadCameraJson(const fs::path& path) {
  return CameraFromJson(io_internal::ParseJsonFile(path), path.string());
}

void WriteCameraJson(const fs::path& path, const Camera& camera) {
  WriteTextAtomic(path, io_internal::DumpJson(CameraToJson(camera)));
}

// ---------------------------------------------------------------------------------------
// Scene writers

void WriteSceneCamera(const fs::path& path, const std::map<int, Camera>& cameras) {
  OrderedJson json = OrderedJson::object();
  for (const auto& [im_id, camera] : cameras) json[std::to_string(im_id)] = CameraToJson(camera);
  WriteTextAtomic(path, io_internal::DumpJson(json));
}

void WriteSceneGt(const fs::path& path, const std::map<int, std::vector<GtInstance>>& gt) {
  OrderedJson json = OrderedJson::object();
  for (const auto& [im_id, instances] : gt) {
    OrderedJson list = OrderedJson::array();
    for (const GtInstance& g : instances) {
      OrderedJson e = OrderedJson::object();
      e["cam_R_m2c"] = g.cam_from_model.RotationRowMajor();
      const Eigen::Vector3d& t = g.cam_from_model.translation;
      e["cam_t_m2c"] = OrderedJson::array({t.x(), t.y(), t.z()});
      e["obj_id"] = g.obj_id;
      list.push_back(e);
    }
    json[std::to_string(im_id)] = list;
  }
  WriteTextAtomic(path, io_internal::DumpJson(json));
}

void WriteSceneGtInfo(const fs::path& path, const std::map<int, std::vector<GtInfo>>& info) {
  OrderedJson json = OrderedJson::object();
  for (const auto& [im_id, instances] : info) {
    OrderedJson list = OrderedJson::array();
    for (const GtInfo& g : instances) {
      OrderedJson e = OrderedJson::object();
      e["bbox_obj"] = RectToJson(g.bbox_obj);
      e["bbox_visib"] = RectToJson(g.bbox_visib);
      e["px_count_all"] = g.px_count_all;
      e["px_count_valid"] = g.px_count_valid;
      e["px_count_visib"] = g.px_count_visib;
      e["visib_fract"] = g.visib_fract;
      list.push_back(e);
    }
    json[std::to_string(im_id)] = list;
  }
  WriteTextAtomic(path, io_internal::DumpJson(json));
}

void WriteTargets(const fs::path& path, const std::vector<Target>& targets) {
  OrderedJson list = OrderedJson::array();
  for (const Target& t : targets) {
    OrderedJson e = OrderedJson::object();
    e["im_id"] = t.im_id;
    e["inst_count"] = t.inst_count;
    e["obj_id"] = t.obj_id;
    e["scene_id"] = t.scene_id;
    list.push_back(e);
  }
  WriteTextAtomic(path, io_internal::DumpJson(list));
}

std::vector<Target> ReadTargets(const fs::path& path) {
  const Json json = io_internal::ParseJsonFile(path);
  CASCADE_INPUT_CHECK(json.is_array(), path.string() << ": expected a JSON list of targets");
  std::vector<Target> out;
  out.reserve(json.size());
  for (size_t i = 0; i < json.size(); ++i) {
    const std::string where = path.string() + ": target " + std::to_string(i);
    CASCADE_INPUT_CHECK(json[i].is_object(), where << ": expected a JSON object");
    Target t;
    t.im_id = io_internal::GetInt(json[i], "im_id", where);
    t.obj_id = io_internal::GetInt(json[i], "obj_id", where);
    t.scene_id = io_internal::GetInt(json[i], "scene_id", where);
    t.inst_count = io_internal::GetInt(json[i], "inst_count", where);
    CASCADE_INPUT_CHECK(t.inst_count > 0, where << ": key 'inst_count' must be positive (got "
                                                << t.inst_count << ")");
    out.push_back(t);
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// BopDataset

BopDataset::BopDataset(fs::path root, std::string split)
    : root_(std::move(root)), split_(std::move(split)) {
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(root_, ec), root_.string() << ": dataset folder not found");
}

fs::path BopDataset::SceneDir(int scene_id) const { return root_ / split_ / Pad6(scene_id); }

std::vector<int> BopDataset::SceneIds() const {
  const fs::path split_dir = root_ / split_;
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(split_dir, ec),
                      split_dir.string() << ": split folder '" << split_ << "' not found");
  std::vector<int> ids;
  for (const fs::directory_entry& entry : fs::directory_iterator(split_dir, ec)) {
    if (!entry.is_directory()) continue;
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.size() > 9 ||
        !std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::isdigit(c); }))
      continue;
    ids.push_back(std::stoi(name));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

SceneData BopDataset::ReadScene(int scene_id) const {
  const fs::path dir = SceneDir(scene_id);
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(dir, ec), dir.string() << ": scene folder not found");
  SceneData scene;
  scene.scene_id = scene_id;

  // Dataset-wide camera: the image size when scene_camera.json does not give it.
  std::optional<Camera> dataset_camera;
  if (fs::exists(root_ / "camera.json", ec)) dataset_camera = ReadCameraJson(root_ / "camera.json");

  const fs::path camera_path = dir / "scene_camera.json";
  const Json cameras = io_internal::ParseJsonFile(camera_path);
  for (const auto& [im_id, entry] : ImageEntries(cameras, camera_path)) {
    const std::string where = ImageWhere(camera_path, im_id);
    Camera camera = CameraFromJson(*entry, where);
    if (camera.width == 0) {
      if (dataset_camera) {
        camera.width = dataset_camera->width;
        camera.height = dataset_camera->height;
      } else {
        const fs::path rgb = ImagePath(ColorFolder(dir), im_id);
        const cv::Mat image = ReadImage(rgb, 3, CV_8U);
        camera.width = image.cols;
        camera.height = image.rows;
      }
    }
    camera.CheckSensor(where);
    scene.cameras[im_id] = camera;
  }

  const fs::path gt_path = dir / "scene_gt.json";
  if (fs::exists(gt_path, ec)) {
    const Json gt = io_internal::ParseJsonFile(gt_path);
    for (const auto& [im_id, entry] : ImageEntries(gt, gt_path)) {
      const std::string where = ImageWhere(gt_path, im_id);
      CASCADE_INPUT_CHECK(entry->is_array(), where << ": expected a list of instances");
      CASCADE_INPUT_CHECK(scene.cameras.count(im_id),
                          where << ": no camera for this image in " << camera_path.string());
      std::vector<GtInstance>& list = scene.gt[im_id];
      for (size_t i = 0; i < entry->size(); ++i) {
        const std::string w = where + ": instance " + std::to_string(i);
        const Json& e = (*entry)[i];
        GtInstance g;
        g.obj_id = io_internal::GetInt(e, "obj_id", w);
        const std::vector<double> r = io_internal::GetNumbers(e, "cam_R_m2c", w, 9);
        const std::vector<double> t = io_internal::GetNumbers(e, "cam_t_m2c", w, 3);
        g.cam_from_model = Rigid3d::FromRowMajor(r, t);
        const Eigen::Matrix3d& rot = g.cam_from_model.rotation;
        CASCADE_INPUT_CHECK((rot.transpose() * rot - Eigen::Matrix3d::Identity()).norm() < 0.05 &&
                                rot.determinant() > 0,
                            w << ": key 'cam_R_m2c' must be a rotation matrix (row-major)");
        list.push_back(g);
      }
    }
  }

  const fs::path info_path = dir / "scene_gt_info.json";
  if (fs::exists(info_path, ec)) {
    const Json info = io_internal::ParseJsonFile(info_path);
    for (const auto& [im_id, entry] : ImageEntries(info, info_path)) {
      const std::string where = ImageWhere(info_path, im_id);
      CASCADE_INPUT_CHECK(entry->is_array(), where << ": expected a list of instances");
      const auto gt_it = scene.gt.find(im_id);
      const size_t expected = gt_it == scene.gt.end() ? 0 : gt_it->second.size();
      CASCADE_INPUT_CHECK(entry->size() == expected, where << ": has " << entry->size()
                                                           << " instances but scene_gt.json has "
                                                           << expected);
      std::vector<GtInfo>& list = scene.gt_info[im_id];
      for (size_t i = 0; i < entry->size(); ++i) {
        const std::string w = where + ": instance " + std::to_string(i);
        const Json& e = (*entry)[i];
        GtInfo g;
        g.bbox_obj = RectFromJson(e, "bbox_obj", w);
        g.bbox_visib = RectFromJson(e, "bbox_visib", w);
        g.px_count_all = io_internal::GetInt(e, "px_count_all", w);
        g.px_count_valid = io_internal::GetInt(e, "px_count_valid", w);
        g.px_count_visib = io_internal::GetInt(e, "px_count_visib", w);
        g.visib_fract = io_internal::GetNumber(e, "visib_fract", w);
        list.push_back(g);
      }
    }
  }
  return scene;
}

RgbdFrame BopDataset::LoadFrame(int scene_id, int im_id, const SceneData& scene) const {
  const fs::path dir = SceneDir(scene_id);
  const auto cam_it = scene.cameras.find(im_id);
  CASCADE_INPUT_CHECK(cam_it != scene.cameras.end(), (dir / "scene_camera.json").string()
                                                         << ": no camera for image " << im_id);
  RgbdFrame frame;
  frame.camera = cam_it->second;
  frame.name = split_ + "/" + Pad6(scene_id) + "/" + Pad6(im_id);
  const fs::path rgb_path = ImagePath(ColorFolder(dir), im_id);
  frame.rgb = ReadImage(rgb_path, 3, CV_8U);
  CASCADE_INPUT_CHECK(frame.rgb.cols == frame.camera.width && frame.rgb.rows == frame.camera.height,
                      rgb_path.string() << ": image is " << frame.rgb.cols << "x" << frame.rgb.rows
                                        << " but its camera is " << frame.camera.width << "x"
                                        << frame.camera.height);
  std::error_code ec;
  if (fs::is_directory(dir / "depth", ec)) {
    const fs::path depth_path = dir / "depth" / (Pad6(im_id) + ".png");
    const cv::Mat raw = ReadImage(depth_path, 1, CV_16U);
    CASCADE_INPUT_CHECK(raw.cols == frame.camera.width && raw.rows == frame.camera.height,
                        depth_path.string()
                            << ": image is " << raw.cols << "x" << raw.rows << " but its camera is "
                            << frame.camera.width << "x" << frame.camera.height);
    frame.depth = DepthToMillimetres(raw, frame.camera.depth_scale);
  }
  frame.Check();
  return frame;
}

cv::Mat BopDataset::LoadVisibleMask(int scene_id, int im_id, int gt_index) const {
  const fs::path path =
      SceneDir(scene_id) / "mask_visib" / (Pad6(im_id) + "_" + Pad6(gt_index) + ".png");
  const cv::Mat raw = ReadImage(path, 1, CV_8U);
  return raw > 0;
}

std::vector<Target> BopDataset::ReadTargets(const std::optional<fs::path>& path) const {
  const fs::path file = path ? *path : root_ / "test_targets_bop19.json";
  std::error_code ec;
  if (path || fs::exists(file, ec)) return cascade::ReadTargets(file);
  std::vector<Target> out;
  for (int scene_id : SceneIds()) {
    const SceneData scene = ReadScene(scene_id);
    for (const auto& [im_id, instances] : scene.gt) {
      std::map<int, int> counts;
      for (const GtInstance& g : instances) ++counts[g.obj_id];
      for (const auto& [obj_id, count] : counts) out.push_back({scene_id, im_id, obj_id, count});
    }
  }
  return out;
}

}  // namespace cascade
