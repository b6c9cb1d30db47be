// BOP results CSV and detections JSON.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "core/errors.h"
#include "io/io.h"
#include "io/io_internal.h"

namespace cascade {

using io_internal::Json;
using io_internal::OrderedJson;

namespace {

constexpr const char* kCsvHeader = "scene_id,im_id,obj_id,score,R,t,time";

// Shortest text that reads back as the same double.
std::string Num(double v) {
  char buffer[40];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  return buffer;
}

std::string CsvRows(const std::vector<PoseEstimate>& estimates) {
  std::string out;
  for (const PoseEstimate& e : estimates) {
    out += std::to_string(e.scene_id) + "," + std::to_string(e.im_id) + "," +
           std::to_string(e.obj_id) + "," + Num(e.score) + ",";
    const std::vector<double> r = e.cam_from_model.RotationRowMajor();
    for (int i = 0; i < 9; ++i) {
      if (i) out += ' ';
      out += Num(r[i]);
    }
    out += ",";
    for (int i = 0; i < 3; ++i) {
      if (i) out += ' ';
      out += Num(e.cam_from_model.translation[i]);
    }
    out += ',';
    out += Num(e.time_s);
    out += '\n';
  }
  return out;
}

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!s.empty() && s.back() == sep) parts.push_back("");
  return parts;
}

double ParseDouble(const std::string& text, const std::string& where) {
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  CASCADE_INPUT_CHECK(end != begin && *end == '\0' && errno != ERANGE && std::isfinite(v),
                      where << ": expected a number, got '" << text << "'");
  return v;
}

int ParseInt(const std::string& text, const std::string& where) {
  const double v = ParseDouble(text, where);
  CASCADE_INPUT_CHECK(v == std::floor(v) && std::abs(v) < 2147483647.0,
                      where << ": expected an integer, got '" << text << "'");
  return static_cast<int>(v);
}

std::vector<double> ParseList(const std::string& text, const std::string& where, size_t size) {
  std::istringstream in(text);
  std::vector<double> out;
  std::string token;
  while (in >> token) out.push_back(ParseDouble(token, where));
  CASCADE_INPUT_CHECK(out.size() == size, where << ": expected " << size
                                                << " space-separated values, got " << out.size());
  return out;
}

}  // namespace

void WriteResultsCsv(const fs::path& path, const std::vector<PoseEstimate>& estimates) {
  WriteTextAtomic(path, std::string(kCsvHeader) + "\n" + CsvRows(estimates));
}

void AppendResultsCsv(const fs::path& path, const std::vector<PoseEstimate>& estimates) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  const bool fresh = !fs::exists(path, ec) || fs::file_size(path, ec) == 0;
  std::ofstream out(path, std::ios::binary | std::ios::app);
  CASCADE_INPUT_CHECK(
      out.good(), path.string() << ": cannot open for appending (" << std::strerror(errno) << ")");
  if (fresh) out << kCsvHeader << "\n";
  out << CsvRows(estimates);
  out.flush();
  CASCADE_INPUT_CHECK(out.good(), path.string()
                                      << ": write failed (" << std::strerror(errno) << ")");
}

std::vector<PoseEstimate> ReadResultsCsv(const fs::path& path) {
  const std::string text = io_internal::ReadTextFile(path);
  std::istringstream in(text);
  std::string line;
  std::vector<PoseEstimate> out;
  int line_no = 0;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (!header_seen) {
      header_seen = true;
      CASCADE_INPUT_CHECK(line == kCsvHeader,
                          path.string() << ": line 1: expected the header '" << kCsvHeader << "'");
      continue;
    }
    const std::string where = path.string() + ": line " + std::to_string(line_no);
    const std::vector<std::string> cols = Split(line, ',');
    CASCADE_INPUT_CHECK(cols.size() == 7,
                        where << ": expected 7 comma-separated columns, got " << cols.size());
    PoseEstimate e;
    e.scene_id = ParseInt(cols[0], where + ": column 'scene_id'");
    e.im_id = ParseInt(cols[1], where + ": column 'im_id'");
    e.obj_id = ParseInt(cols[2], where + ": column 'obj_id'");
    e.score = ParseDouble(cols[3], where + ": column 'score'");
    e.cam_from_model = Rigid3d::FromRowMajor(ParseList(cols[4], where + ": column 'R'", 9),
                                             ParseList(cols[5], where + ": column 't'", 3));
    e.time_s = ParseDouble(cols[6], where + ": column 'time'");
    out.push_back(e);
  }
  CASCADE_INPUT_CHECK(header_seen,
                      path.string() << ": empty file, expected the header '" << kCsvHeader << "'");
  return out;
}

// ---------------------------------------------------------------------------------------
// Detections JSON

void WriteDetectionsJson(const fs::path& path, const FrameDetections& d) {
  OrderedJson json = OrderedJson::object();
  json["frame"] = d.frame;
  OrderedJson times = OrderedJson::object();
  for (const auto& [stage, ms] : d.time_ms) times[stage] = ms;
  json["time_ms"] = times;
  OrderedJson counts = OrderedJson::object();
  for (const auto& [stage, n] : d.counts) counts[stage] = n;
  json["counts"] = counts;
  OrderedJson list = OrderedJson::array();
  for (const DetectionRecord& r : d.detections) {
    OrderedJson e = OrderedJson::object();
    e["obj_id"] = r.obj_id;
    e["score"] = r.score;
    e["bbox"] = OrderedJson::array({r.bbox.x, r.bbox.y, r.bbox.width, r.bbox.height});
    e["template_id"] = r.template_id;
    e["scale"] = r.scale;
    e["R"] = r.cam_from_model.RotationRowMajor();
    const Eigen::Vector3d& t = r.cam_from_model.translation;
    e["t"] = OrderedJson::array({t.x(), t.y(), t.z()});
    if (r.refine) {
      OrderedJson refine = OrderedJson::object();
      refine["initial_score"] = r.refine->initial_score;
      refine["final_score"] = r.refine->final_score;
      refine["generations"] = r.refine->generations;
      refine["termination"] = r.refine->termination;
      refine["hypothesis"] = r.refine->hypothesis;
      refine["hypotheses_refined"] = r.refine->hypotheses_refined;
      e["refine"] = refine;
    }
    if (!r.score_parts.empty()) {
      OrderedJson parts = OrderedJson::object();
      for (const auto& [name, value] : r.score_parts) parts[name] = value;
      e["score_parts"] = parts;
    }
    list.push_back(e);
  }
  json["detections"] = list;
  WriteTextAtomic(path, io_internal::DumpJson(json));
}

FrameDetections ReadDetectionsJson(const fs::path& path) {
  const std::string file = path.string();
  // Ordered, so that the stage order of time_ms and counts survives a round trip.
  OrderedJson json;
  try {
    json = OrderedJson::parse(io_internal::ReadTextFile(path));
  } catch (const OrderedJson::exception& e) {  // parse errors, numbers out of range
    throw InputError(file + ": malformed JSON (" + e.what() + ")");
  }
  CASCADE_INPUT_CHECK(json.is_object(), file << ": expected a JSON object");
  // The typed getters work on nlohmann::json; convert the leaf objects where order is not
  // needed.
  const Json plain = Json::parse(json.dump());
  FrameDetections d;
  d.frame = io_internal::GetString(plain, "frame", file);
  const auto read_stages = [&](const std::string& key, auto* out) {
    CASCADE_INPUT_CHECK(json.contains(key), file << ": key '" << key << "' missing");
    const OrderedJson& obj = json[key];
    CASCADE_INPUT_CHECK(obj.is_object(), file << ": key '" << key << "' must be an object");
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      const std::string what = file + ": key '" + key + "." + it.key() + "'";
      const Json value = Json::parse(it.value().dump());
      using Value = typename std::remove_reference_t<decltype(*out)>::value_type::second_type;
      if constexpr (std::is_same_v<Value, double>) {
        out->emplace_back(it.key(), io_internal::AsNumber(value, what));
      } else {
        CASCADE_INPUT_CHECK(value.is_number_integer(), what << " must be an integer");
        out->emplace_back(it.key(), value.get<long long>());
      }
    }
  };
  read_stages("time_ms", &d.time_ms);
  read_stages("counts", &d.counts);
  const Json& list = io_internal::Key(plain, "detections", file);
  CASCADE_INPUT_CHECK(list.is_array(), file << ": key 'detections' must be a list");
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string where = file + ": detection " + std::to_string(i);
    const Json& e = list[i];
    CASCADE_INPUT_CHECK(e.is_object(), where << ": expected a JSON object");
    DetectionRecord r;
    r.obj_id = io_internal::GetInt(e, "obj_id", where);
    r.score = io_internal::GetNumber(e, "score", where);
    const std::vector<double> b = io_internal::GetNumbers(e, "bbox", where, 4);
    r.bbox = cv::Rect(static_cast<int>(std::lround(b[0])), static_cast<int>(std::lround(b[1])),
                      static_cast<int>(std::lround(b[2])), static_cast<int>(std::lround(b[3])));
    r.template_id = io_internal::GetInt(e, "template_id", where);
    r.scale = io_internal::GetNumber(e, "scale", where);
    r.cam_from_model = Rigid3d::FromRowMajor(io_internal::GetNumbers(e, "R", where, 9),
                                             io_internal::GetNumbers(e, "t", where, 3));
    if (io_internal::HasKey(e, "refine")) {
      const Json& f = e["refine"];
      const std::string w = where + ": refine";
      RefineRecord rr;
      rr.initial_score = io_internal::GetNumber(f, "initial_score", w);
      rr.final_score = io_internal::GetNumber(f, "final_score", w);
      rr.generations = io_internal::GetInt(f, "generations", w);
      rr.termination = io_internal::GetString(f, "termination", w);
      if (io_internal::HasKey(f, "hypothesis"))
        rr.hypothesis = io_internal::GetInt(f, "hypothesis", w);
      if (io_internal::HasKey(f, "hypotheses_refined"))
        rr.hypotheses_refined = io_internal::GetInt(f, "hypotheses_refined", w);
      r.refine = rr;
    }
    if (io_internal::HasKey(e, "score_parts")) {
      // In the file's order (the ordered document, not the plain one).
      const OrderedJson& parts = json["detections"][i]["score_parts"];
      CASCADE_INPUT_CHECK(parts.is_object(),
                          where << ": score_parts: expected an object of name: number");
      for (auto it = parts.begin(); it != parts.end(); ++it) {
        const Json value = Json::parse(it.value().dump());
        r.score_parts.emplace_back(
            it.key(), io_internal::AsNumber(value, where + ": score_parts." + it.key()));
      }
    }
    d.detections.push_back(r);
  }
  return d;
}

}  // namespace cascade
