// errors.csv and timing.csv: written row by row (appended and flushed per image) and read back by
// column name, so a resumed run can aggregate every image.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "core/errors.h"
#include "eval/eval.h"

namespace cascade {

namespace {

namespace fs = std::filesystem;

// Seven significant digits (errors, fractions); infinity and NaN as an empty field.
std::string Num(double v) {
  if (!std::isfinite(v)) return "";
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%.7g", v);
  return buffer;
}

// Milliseconds to the microsecond.
std::string Ms(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%.3f", std::isfinite(v) ? v : 0.0);
  return buffer;
}

// Free text in one CSV field: no commas or line breaks.
std::string Field(const std::string& text) {
  std::string out = text;
  for (char& c : out)
    if (c == ',' || c == '\n' || c == '\r') c = c == ',' ? ';' : ' ';
  return out;
}

std::string TauName(double tau) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "vsd_tau_%g", tau);
  return buffer;
}

void AppendText(const fs::path& path, const std::string& header, const std::string& rows) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  const bool fresh = !fs::exists(path, ec) || fs::file_size(path, ec) == 0;
  std::ofstream out(path, std::ios::binary | std::ios::app);
  CASCADE_INPUT_CHECK(
      out.good(), path.string() << ": cannot open for appending (" << std::strerror(errno) << ")");
  if (fresh) out << header << "\n";
  out << rows;
  out.flush();
  CASCADE_INPUT_CHECK(out.good(), path.string()
                                      << ": write failed (" << std::strerror(errno) << ")");
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(line);
  while (std::getline(in, part, ',')) parts.push_back(part);
  if (!line.empty() && line.back() == ',') parts.push_back("");
  return parts;
}

// A CSV read by column name; every row must have the header's column count.
struct CsvTable {
  fs::path path;
  std::map<std::string, int> columns;
  std::vector<std::string> names;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line_numbers;

  static CsvTable Read(const fs::path& path) {
    CsvTable t;
    t.path = path;
    std::ifstream in(path, std::ios::binary);
    CASCADE_INPUT_CHECK(in.good(), path.string() << ": cannot open for reading");
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      std::vector<std::string> cols = SplitCsv(line);
      if (t.names.empty()) {
        t.names = cols;
        for (size_t i = 0; i < cols.size(); ++i) t.columns[cols[i]] = static_cast<int>(i);
        continue;
      }
      CASCADE_INPUT_CHECK(cols.size() == t.names.size(),
                          path.string() << ": line " << line_no << ": expected " << t.names.size()
                                        << " columns, got " << cols.size());
      t.rows.push_back(std::move(cols));
      t.line_numbers.push_back(line_no);
    }
    CASCADE_INPUT_CHECK(!t.names.empty(), path.string() << ": empty file, expected a header");
    return t;
  }

  std::string Where(size_t row, const std::string& column) const {
    return path.string() + ": line " + std::to_string(line_numbers[row]) + ": column '" + column +
           "'";
  }
  int Column(const std::string& name) const {
    const auto it = columns.find(name);
    CASCADE_INPUT_CHECK(it != columns.end(), path.string() << ": column '" << name << "' missing");
    return it->second;
  }
  const std::string& Text(size_t row, const std::string& column) const {
    return rows[row][Column(column)];
  }
  double Double(size_t row, const std::string& column, bool empty_is_inf = false) const {
    const std::string& text = Text(row, column);
    if (text.empty() && empty_is_inf) return kNoError;
    const char* begin = text.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    CASCADE_INPUT_CHECK(end != begin && *end == '\0' && errno != ERANGE && std::isfinite(v),
                        Where(row, column) << ": expected a finite number, got '" << text << "'");
    return v;
  }
  // Ids and counts: integers within int's range.
  long long Int(size_t row, const std::string& column) const {
    const double v = Double(row, column);
    CASCADE_INPUT_CHECK(v == std::floor(v) && std::abs(v) <= 2147483647.0,
                        Where(row, column) << ": expected an integer of at most 10 digits, got '"
                                           << Text(row, column) << "'");
    return static_cast<long long>(v);
  }
};

constexpr double kRadToDeg = 180.0 / M_PI;

}  // namespace

void AppendErrorsCsv(const fs::path& path, const std::vector<TargetRecord>& rows,
                     const std::vector<double>& taus) {
  std::string header =
      "scene_id,im_id,obj_id,instance,gt_index,visib_fract,diameter_mm,image_"
      "width,metric,"
      "detected,score,pose_error_mm,rot_err_deg,trans_err_mm,mssd_mm,mspd_px";
  for (double tau : taus) header += std::string(",") + TauName(tau);
  header += ",failure";
  std::string text;
  for (const TargetRecord& r : rows) {
    text += std::to_string(r.scene_id) + "," + std::to_string(r.im_id) + "," +
            std::to_string(r.obj_id) + "," + std::to_string(r.instance) + "," +
            std::to_string(r.gt_index) + "," + Num(r.visib_fract) + "," + Num(r.diameter) + "," +
            std::to_string(r.image_width) + "," + (r.symmetric ? "ADI" : "ADD") + "," +
            (r.detected ? "1" : "0") + "," + (r.detected ? Num(r.score) : "") + "," +
            Num(r.pose_error) + "," + Num(r.rotation_error * kRadToDeg) + "," +
            Num(r.translation_error) + "," + Num(r.mssd) + "," + Num(r.mspd);
    for (size_t k = 0; k < taus.size(); ++k)
      text += std::string(",") + (k < r.vsd.size() ? Num(r.vsd[k]) : std::string());
    text += std::string(",") + Field(r.failure) + "\n";
  }
  AppendText(path, header, text);
}

std::vector<TargetRecord> ReadErrorsCsv(const fs::path& path) {
  const CsvTable t = CsvTable::Read(path);
  std::vector<std::string> tau_columns;
  for (const std::string& name : t.names)
    if (name.rfind("vsd_tau_", 0) == 0) tau_columns.push_back(name);
  std::vector<TargetRecord> out;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    TargetRecord r;
    r.scene_id = static_cast<int>(t.Int(i, "scene_id"));
    r.im_id = static_cast<int>(t.Int(i, "im_id"));
    r.obj_id = static_cast<int>(t.Int(i, "obj_id"));
    r.instance = static_cast<int>(t.Int(i, "instance"));
    r.gt_index = static_cast<int>(t.Int(i, "gt_index"));
    r.visib_fract = t.Text(i, "visib_fract").empty() ? -1.0 : t.Double(i, "visib_fract");
    r.diameter = t.Double(i, "diameter_mm");
    r.image_width = static_cast<int>(t.Int(i, "image_width"));
    const std::string& metric = t.Text(i, "metric");
    CASCADE_INPUT_CHECK(metric == "ADD" || metric == "ADI",
                        t.Where(i, "metric") << ": expected ADD or ADI, got '" << metric << "'");
    r.symmetric = metric == "ADI";
    r.detected = t.Int(i, "detected") != 0;
    r.score = r.detected ? t.Double(i, "score") : 0.0;
    r.pose_error = t.Double(i, "pose_error_mm", true);
    r.rotation_error = t.Double(i, "rot_err_deg", true) / kRadToDeg;
    r.translation_error = t.Double(i, "trans_err_mm", true);
    r.mssd = t.Double(i, "mssd_mm", true);
    r.mspd = t.Double(i, "mspd_px", true);
    bool any_vsd = false;
    for (const std::string& c : tau_columns) any_vsd = any_vsd || !t.Text(i, c).empty();
    // A row without any VSD value: VSD was not computed, unless the target is undetected.
    if (any_vsd || !r.detected)
      for (const std::string& c : tau_columns) r.vsd.push_back(t.Double(i, c, true));
    r.failure = t.Text(i, "failure");
    out.push_back(r);
  }
  return out;
}

namespace {
constexpr const char* kTimingHeader =
    "scene_id,im_id,status,targets,detections,true_positives,false_positives,"
    "scales,windows,"
    "after_prefilter,after_depth_gate,candidates,verified,after_nms,load_ms,features_ms,"
    "prefilter_ms,hashing_ms,"
    "verify_ms,nms_ms,refine_ms,detect_ms,eval_ms";
}  // namespace

void AppendTimingCsv(const fs::path& path, const std::vector<ImageRecord>& rows) {
  std::string text;
  for (const ImageRecord& r : rows) {
    text += std::to_string(r.scene_id) + "," + std::to_string(r.im_id) + "," +
            (r.ok ? "ok" : "failed") + "," + std::to_string(r.targets) + "," +
            std::to_string(r.detections) + "," + std::to_string(r.true_positives) + "," +
            std::to_string(r.false_positives) + "," + std::to_string(r.scales) + "," +
            std::to_string(r.windows) + "," + std::to_string(r.after_prefilter) + "," +
            std::to_string(r.after_depth_gate) + "," + std::to_string(r.candidates) + "," +
            std::to_string(r.verified) + "," + std::to_string(r.after_nms) + "," + Ms(r.load_ms) +
            "," + Ms(r.features_ms) + "," + Ms(r.prefilter_ms) + "," + Ms(r.hashing_ms) + "," +
            Ms(r.verify_ms) + "," + Ms(r.nms_ms) + "," + Ms(r.refine_ms) + "," + Ms(r.detect_ms) +
            "," + Ms(r.eval_ms) + "\n";
  }
  AppendText(path, kTimingHeader, text);
}

std::vector<ImageRecord> ReadTimingCsv(const fs::path& path) {
  const CsvTable t = CsvTable::Read(path);
  std::vector<ImageRecord> out;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    ImageRecord r;
    r.scene_id = static_cast<int>(t.Int(i, "scene_id"));
    r.im_id = static_cast<int>(t.Int(i, "im_id"));
    const std::string& status = t.Text(i, "status");
    CASCADE_INPUT_CHECK(status == "ok" || status == "failed",
                        t.Where(i, "status") << ": expected ok or failed, got '" << status << "'");
    r.ok = status == "ok";
    r.targets = static_cast<int>(t.Int(i, "targets"));
    r.detections = static_cast<int>(t.Int(i, "detections"));
    r.true_positives = static_cast<int>(t.Int(i, "true_positives"));
    r.false_positives = static_cast<int>(t.Int(i, "false_positives"));
    r.scales = static_cast<int>(t.Int(i, "scales"));
    r.windows = t.Int(i, "windows");
    r.after_prefilter = t.Int(i, "after_prefilter");
    r.after_depth_gate = t.Int(i, "after_depth_gate");
    r.candidates = t.Int(i, "candidates");
    r.verified = t.Int(i, "verified");
    r.after_nms = t.Int(i, "after_nms");
    const auto ms = [&](const char* c) { return t.Text(i, c).empty() ? 0.0 : t.Double(i, c); };
    r.load_ms = ms("load_ms");
    r.features_ms = ms("features_ms");
    r.prefilter_ms = ms("prefilter_ms");
    r.hashing_ms = ms("hashing_ms");
    r.verify_ms = ms("verify_ms");
    r.nms_ms = ms("nms_ms");
    r.refine_ms = ms("refine_ms");
    r.detect_ms = ms("detect_ms");
    r.eval_ms = ms("eval_ms");
    out.push_back(r);
  }
  return out;
}

constexpr const char* kScoredHeader = "scene_id,im_id,obj_id,score,true_positive";

void AppendMissesCsv(const fs::path& path, const std::vector<MissRecord>& rows) {
  std::string text;
  for (const MissRecord& r : rows)
    text += std::to_string(r.scene_id) + "," + std::to_string(r.im_id) + "," +
            std::to_string(r.obj_id) + "," + std::to_string(r.gt_index) + "," + Num(r.visib_fract) +
            "," + ToString(r.cause) + "\n";
  AppendText(path, "scene_id,im_id,obj_id,gt_index,visib_fract,cause", text);
}

void AppendScoredCsv(const fs::path& path, const std::vector<ScoredDetection>& rows) {
  std::string header = kScoredHeader;
  for (const std::string& name : ScoredParts()) header += "," + name;
  std::string text;
  char number[32];
  for (const ScoredDetection& r : rows) {
    std::snprintf(number, sizeof(number), "%.6f", r.score);
    text += std::to_string(r.scene_id) + "," + std::to_string(r.im_id) + "," +
            std::to_string(r.obj_id) + "," + number + "," + (r.true_positive ? "1" : "0");
    for (size_t k = 0; k < ScoredParts().size(); ++k) {
      text += ",";
      if (k < r.parts.size() && std::isfinite(r.parts[k])) {
        std::snprintf(number, sizeof(number), "%.4f", r.parts[k]);
        text += number;
      }
    }
    text += "\n";
  }
  AppendText(path, header, text);
}

std::vector<ScoredDetection> ReadScoredCsv(const fs::path& path) {
  const CsvTable t = CsvTable::Read(path);
  std::vector<ScoredDetection> out;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    ScoredDetection r;
    r.scene_id = static_cast<int>(t.Int(i, "scene_id"));
    r.im_id = static_cast<int>(t.Int(i, "im_id"));
    r.obj_id = static_cast<int>(t.Int(i, "obj_id"));
    r.score = t.Double(i, "score");
    const long long tp = t.Int(i, "true_positive");
    CASCADE_INPUT_CHECK(tp == 0 || tp == 1, t.Where(i, "true_positive")
                                                << ": expected 0 or 1, got " << tp);
    r.true_positive = tp == 1;
    // The parts' columns (absent in files of earlier releases; empty where the detector gave none).
    for (const std::string& name : ScoredParts()) {
      const bool present = t.columns.count(name) > 0 && !t.Text(i, name).empty();
      r.parts.push_back(present ? t.Double(i, name) : std::numeric_limits<double>::quiet_NaN());
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace cascade
