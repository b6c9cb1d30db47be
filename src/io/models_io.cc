// BOP models folder: models_info.json and obj_NNNNNN.ply.
#include <cmath>
#include <cstdio>
#include <exception>

#include "core/errors.h"
#include "io/io.h"
#include "io/io_internal.h"

namespace cascade {

using io_internal::Json;
using io_internal::OrderedJson;

std::string ModelFileName(int id) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "obj_%06d.ply", id);
  return buffer;
}

std::map<int, ModelInfo> ReadModelsInfo(const fs::path& path) {
  const Json json = io_internal::ParseJsonFile(path);
  CASCADE_INPUT_CHECK(json.is_object(), path.string() << ": expected a JSON object of object ids");
  std::map<int, ModelInfo> out;
  for (const auto& [key, entry] : json.items()) {
    const int id = io_internal::ParseIdKey(key, path.string());
    const std::string where = path.string() + ": object " + key;
    CASCADE_INPUT_CHECK(entry.is_object(), where << ": expected a JSON object");
    ModelInfo info;
    info.id = id;
    info.diameter = io_internal::GetNumber(entry, "diameter", where);
    CASCADE_INPUT_CHECK(info.diameter > 0,
                        where << ": key 'diameter' must be positive (got " << info.diameter << ")");
    const char* axes[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      info.min[k] = io_internal::GetNumber(entry, std::string("min_") + axes[k], where);
      info.size[k] = io_internal::GetNumber(entry, std::string("size_") + axes[k], where);
    }
    if (io_internal::HasKey(entry, "symmetries_discrete")) {
      const Json& list = entry["symmetries_discrete"];
      const std::string what = where + ": key 'symmetries_discrete'";
      CASCADE_INPUT_CHECK(list.is_array(), what << " must be a list of 16-value matrices");
      for (size_t i = 0; i < list.size(); ++i) {
        const std::vector<double> m16 =
            io_internal::AsNumbers(list[i], what + "[" + std::to_string(i) + "]", 16);
        Eigen::Matrix4d m;
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) m(r, c) = m16[4 * r + c];
        CASCADE_INPUT_CHECK(std::abs(m(3, 0)) < 1e-9 && std::abs(m(3, 1)) < 1e-9 &&
                                std::abs(m(3, 2)) < 1e-9 && std::abs(m(3, 3) - 1) < 1e-9,
                            what << "[" << i << "] must end with the row 0 0 0 1");
        const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
        CASCADE_INPUT_CHECK(
            (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() < 0.05 && r.determinant() > 0,
            what << "[" << i << "] must hold a rotation matrix");
        info.symmetries_discrete.push_back(Rigid3d::FromMatrix(m));
      }
    }
    if (io_internal::HasKey(entry, "symmetries_continuous")) {
      const Json& list = entry["symmetries_continuous"];
      const std::string what = where + ": key 'symmetries_continuous'";
      CASCADE_INPUT_CHECK(list.is_array(), what << " must be a list of {axis, offset}");
      for (size_t i = 0; i < list.size(); ++i) {
        const std::string item = what + "[" + std::to_string(i) + "]";
        const std::vector<double> axis = io_internal::GetNumbers(list[i], "axis", item, 3);
        const std::vector<double> offset = io_internal::GetNumbers(list[i], "offset", item, 3);
        ContinuousSymmetry sym;
        sym.axis = Eigen::Vector3d(axis[0], axis[1], axis[2]);
        CASCADE_INPUT_CHECK(sym.axis.norm() > 1e-9, item << ": key 'axis' must be non-zero");
        sym.axis.normalize();
        sym.offset = Eigen::Vector3d(offset[0], offset[1], offset[2]);
        info.symmetries_continuous.push_back(sym);
      }
    }
    out[id] = std::move(info);
  }
  return out;
}

void WriteModelsInfo(const fs::path& path, const std::map<int, ModelInfo>& info) {
  OrderedJson json = OrderedJson::object();
  for (const auto& [id, m] : info) {
    OrderedJson entry = OrderedJson::object();
    entry["diameter"] = m.diameter;
    entry["min_x"] = m.min.x();
    entry["min_y"] = m.min.y();
    entry["min_z"] = m.min.z();
    entry["size_x"] = m.size.x();
    entry["size_y"] = m.size.y();
    entry["size_z"] = m.size.z();
    if (!m.symmetries_discrete.empty()) {
      OrderedJson list = OrderedJson::array();
      for (const Rigid3d& s : m.symmetries_discrete) {
        const Eigen::Matrix4d mat = s.ToMatrix();
        OrderedJson values = OrderedJson::array();
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) values.push_back(mat(r, c));
        list.push_back(values);
      }
      entry["symmetries_discrete"] = list;
    }
    if (!m.symmetries_continuous.empty()) {
      OrderedJson list = OrderedJson::array();
      for (const ContinuousSymmetry& s : m.symmetries_continuous) {
        OrderedJson item = OrderedJson::object();
        item["axis"] = {s.axis.x(), s.axis.y(), s.axis.z()};
        item["offset"] = {s.offset.x(), s.offset.y(), s.offset.z()};
        list.push_back(item);
      }
      entry["symmetries_continuous"] = list;
    }
    json[std::to_string(id)] = entry;
  }
  WriteTextAtomic(path, io_internal::DumpJson(json));
}

std::vector<ObjectModel> LoadObjectModels(const fs::path& models_dir, const std::vector<int>& ids) {
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(models_dir, ec), models_dir.string()
                                                            << ": models folder not found");
  const fs::path info_path = models_dir / "models_info.json";
  const std::map<int, ModelInfo> info = ReadModelsInfo(info_path);
  std::vector<int> wanted = ids;
  if (wanted.empty())
    for (const auto& [id, m] : info) wanted.push_back(id);
  CASCADE_INPUT_CHECK(!wanted.empty(), info_path.string() << ": lists no objects");
  for (int id : wanted)
    CASCADE_INPUT_CHECK(info.count(id), info_path.string()
                                            << ": object " << id << " not listed (requested)");

  std::vector<ObjectModel> models(wanted.size());
  std::vector<std::exception_ptr> errors(wanted.size());
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < static_cast<int>(wanted.size()); ++i) {
    try {
      const int id = wanted[i];
      const ModelInfo& mi = info.at(id);
      const fs::path mesh_path = models_dir / ModelFileName(id);
      ObjectModel& model = models[i];
      model.id = id;
      model.name = mesh_path.stem().string();
      model.mesh = LoadMesh(mesh_path);
      model.symmetries_discrete = mi.symmetries_discrete;
      model.symmetries_continuous = mi.symmetries_continuous;
      model.ComputeGeometry();
    } catch (...) {
      errors[i] = std::current_exception();
    }
  }
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  for (size_t i = 0; i < models.size(); ++i) {
    const double declared = info.at(wanted[i]).diameter;
    // Beyond 10 % the mesh and its entry do not describe the same object (another file, or
    // other units); a smaller difference is a diameter computed another way.
    CASCADE_INPUT_CHECK(std::abs(models[i].diameter - declared) <= 0.1 * declared,
                        info_path.string() << ": object " << wanted[i] << ": 'diameter' "
                                           << declared << " mm disagrees with its mesh "
                                           << ModelFileName(wanted[i]) << " (" << models[i].diameter
                                           << " mm across): another mesh, or other units than mm?");
    if (std::abs(models[i].diameter - declared) > 1.0) {
      std::fprintf(stderr,
                   "warning: %s: object %d: mesh diameter %.3f mm differs from the declared "
                   "%.3f mm\n",
                   info_path.string().c_str(), wanted[i], models[i].diameter, declared);
    }
  }
  return models;
}

}  // namespace cascade
