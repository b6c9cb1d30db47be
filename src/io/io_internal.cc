#include "io/io_internal.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "io/io.h"

namespace cascade {
namespace io_internal {

std::string ReadTextFile(const fs::path& path) {
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::exists(path, ec), path.string() << ": file not found");
  CASCADE_INPUT_CHECK(!fs::is_directory(path, ec), path.string()
                                                       << ": is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  CASCADE_INPUT_CHECK(
      in.good(), path.string() << ": cannot open for reading (" << std::strerror(errno) << ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  CASCADE_INPUT_CHECK(!in.bad(), path.string() << ": read error");
  return ss.str();
}

Json ParseJsonFile(const fs::path& path) {
  const std::string text = ReadTextFile(path);
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {  // parse errors, and numbers out of double's range
    throw InputError(path.string() + ": malformed JSON (" + e.what() + ")");
  }
}

fs::path TempPathFor(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  fs::path temp = path;
  temp += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  return temp;
}

void CommitTemp(const fs::path& temp, const fs::path& path) {
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw InputError(path.string() + ": cannot write (rename failed: " + ec.message() + ")");
  }
}

std::string DumpJson(const OrderedJson& json) { return json.dump(1) + "\n"; }

const Json& Key(const Json& object, const std::string& key, const std::string& where) {
  CASCADE_INPUT_CHECK(object.is_object(), where << ": expected a JSON object");
  const auto it = object.find(key);
  CASCADE_INPUT_CHECK(it != object.end(), where << ": key '" << key << "' missing");
  return *it;
}

bool HasKey(const Json& object, const std::string& key) {
  return object.is_object() && object.contains(key);
}

double AsNumber(const Json& value, const std::string& what) {
  CASCADE_INPUT_CHECK(value.is_number(),
                      what << " must be a number (got " << value.type_name() << ")");
  const double v = value.get<double>();
  CASCADE_INPUT_CHECK(std::isfinite(v), what << " must be finite");
  return v;
}

int AsInt(const Json& value, const std::string& what) {
  CASCADE_INPUT_CHECK(value.is_number(),
                      what << " must be an integer (got " << value.type_name() << ")");
  const double v = value.get<double>();
  CASCADE_INPUT_CHECK(std::isfinite(v) && v == std::floor(v) && std::abs(v) < 2147483647.0,
                      what << " must be an integer (got " << value.dump() << ")");
  return static_cast<int>(v);
}

std::vector<double> AsNumbers(const Json& value, const std::string& what, int size) {
  CASCADE_INPUT_CHECK(value.is_array(),
                      what << " must be an array of numbers (got " << value.type_name() << ")");
  CASCADE_INPUT_CHECK(size < 0 || static_cast<int>(value.size()) == size,
                      what << " must have " << size << " values (got " << value.size() << ")");
  std::vector<double> out;
  out.reserve(value.size());
  for (size_t i = 0; i < value.size(); ++i)
    out.push_back(AsNumber(value[i], what + "[" + std::to_string(i) + "]"));
  return out;
}

double GetNumber(const Json& object, const std::string& key, const std::string& where) {
  return AsNumber(Key(object, key, where), where + ": key '" + key + "'");
}

int GetInt(const Json& object, const std::string& key, const std::string& where) {
  return AsInt(Key(object, key, where), where + ": key '" + key + "'");
}

std::string GetString(const Json& object, const std::string& key, const std::string& where) {
  const Json& v = Key(object, key, where);
  CASCADE_INPUT_CHECK(v.is_string(), where << ": key '" << key << "' must be a string (got "
                                           << v.type_name() << ")");
  return v.get<std::string>();
}

std::vector<double> GetNumbers(const Json& object, const std::string& key, const std::string& where,
                               int size) {
  return AsNumbers(Key(object, key, where), where + ": key '" + key + "'", size);
}

int ParseIdKey(const std::string& key, const std::string& where) {
  int value = 0;
  const char* begin = key.data();
  const char* end = key.data() + key.size();
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  CASCADE_INPUT_CHECK(!key.empty() && ec == std::errc() && ptr == end && value >= 0,
                      where << ": key '" << key << "' is not a non-negative integer id");
  return value;
}

}  // namespace io_internal

void WriteTextAtomic(const fs::path& path, const std::string& text) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  const fs::path temp = io_internal::TempPathFor(path);
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    CASCADE_INPUT_CHECK(
        out.good(), path.string() << ": cannot open for writing (" << std::strerror(errno) << ")");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out.good()) {
      out.close();
      fs::remove(temp, ec);
      throw InputError(path.string() + ": write failed");
    }
  }
  io_internal::CommitTemp(temp, path);
}

}  // namespace cascade
