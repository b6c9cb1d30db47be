#include "io/ply_check.h"

#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "core/errors.h"
#include "io/io.h"
#include "io/io_internal.h"

namespace cascade::io_internal {
namespace {

enum class Format { kAscii, kBinaryLittle, kBinaryBig };

struct Property {
  std::string name;
  bool is_list = false;
  int count_size = 0;  // bytes of the list count (lists only)
  bool count_float = false;
  int size = 0;  // bytes of the value (or of each list item)
  bool value_float = false;
  bool value_signed = false;
};

struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> properties;
};

// Size in bytes of a PLY scalar type; 0 when unknown.
int TypeSize(const std::string& type, bool* is_float, bool* is_signed) {
  *is_float = type == "float" || type == "float32" || type == "double" || type == "float64";
  *is_signed = *is_float || type == "char" || type == "int8" || type == "short" ||
               type == "int16" || type == "int" || type == "int32";
  if (type == "char" || type == "int8" || type == "uchar" || type == "uint8") return 1;
  if (type == "short" || type == "int16" || type == "ushort" || type == "uint16") return 2;
  if (type == "int" || type == "int32" || type == "uint" || type == "uint32" || type == "float" ||
      type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

// Reads a binary scalar as a double.
double ReadBinary(const unsigned char* p, int size, bool is_float, bool is_signed,
                  bool big_endian) {
  unsigned char b[8];
  std::memcpy(b, p, size);
  const bool swap = big_endian != (std::endian::native == std::endian::big);
  if (swap)
    for (int i = 0; i < size / 2; ++i) std::swap(b[i], b[size - 1 - i]);
  switch (size) {
    case 1:
      return is_signed ? static_cast<double>(static_cast<int8_t>(b[0])) : b[0];
    case 2: {
      uint16_t v;
      std::memcpy(&v, b, 2);
      return is_signed ? static_cast<double>(static_cast<int16_t>(v)) : v;
    }
    case 4: {
      if (is_float) {
        float f;
        std::memcpy(&f, b, 4);
        return f;
      }
      uint32_t v;
      std::memcpy(&v, b, 4);
      return is_signed ? static_cast<double>(static_cast<int32_t>(v)) : v;
    }
    default: {
      double d;
      std::memcpy(&d, b, 8);
      return d;
    }
  }
}

class Body {
 public:
  Body(const std::string& text, size_t offset, Format format, const std::string& name)
      : text_(text), pos_(offset), format_(format), name_(name) {}

  // The next value of the given type; throws when the file ends.
  double Next(int size, bool is_float, bool is_signed, const std::string& what) {
    if (format_ == Format::kAscii) {
      // One record per line: values are separated by blanks, not by line breaks.
      SkipBlanks();
      CASCADE_INPUT_CHECK(pos_ < text_.size() && text_[pos_] != '\n',
                          name_ << ": PLY file is truncated (ends in " << what << ")");
      const char* begin = text_.c_str() + pos_;
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(begin, &end);
      CASCADE_INPUT_CHECK(
          end != begin && (*end == '\0' || std::isspace(static_cast<unsigned char>(*end))),
          name_ << ": bad number in " << what);
      pos_ += static_cast<size_t>(end - begin);
      return Checked(v, is_float, what);
    }
    CASCADE_INPUT_CHECK(pos_ + size <= text_.size(),
                        name_ << ": PLY file is truncated (ends in " << what << ")");
    const double v = ReadBinary(reinterpret_cast<const unsigned char*>(text_.data()) + pos_, size,
                                is_float, is_signed, format_ == Format::kBinaryBig);
    pos_ += size;
    return Checked(v, is_float, what);
  }

  // The end of one element's record: in ASCII the end of its line.
  void EndRecord(const std::string& what) {
    if (format_ != Format::kAscii) return;
    SkipBlanks();
    CASCADE_INPUT_CHECK(
        pos_ >= text_.size() || text_[pos_] == '\n',
        name_ << ": PLY line of " << what << " has more values than its properties");
    if (pos_ < text_.size()) ++pos_;
  }

 private:
  void SkipBlanks() {
    while (pos_ < text_.size() &&
           (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\r'))
      ++pos_;
  }
  double Checked(double v, bool is_float, const std::string& what) const {
    CASCADE_INPUT_CHECK(std::isfinite(v), name_ << ": " << what << " is not finite (" << v << ")");
    CASCADE_INPUT_CHECK(is_float || v == std::floor(v),
                        name_ << ": " << what << " must be an integer (got " << v << ")");
    return v;
  }

  const std::string& text_;
  size_t pos_;
  Format format_;
  const std::string& name_;
};

}  // namespace

void CheckPlyFile(const fs::path& path) {
  const std::string name = path.string();
  const std::string text = ReadTextFile(path);
  CASCADE_INPUT_CHECK(text.rfind("ply\n", 0) == 0 || text.rfind("ply\r\n", 0) == 0,
                      name << ": not a PLY file (the first line is not 'ply')");
  // Header.
  const size_t end_line = text.find("\nend_header");
  CASCADE_INPUT_CHECK(end_line != std::string::npos, name << ": PLY header has no end_header");
  const size_t header_end = end_line + 1;
  size_t body = text.find('\n', header_end);
  CASCADE_INPUT_CHECK(body != std::string::npos, name << ": PLY file ends after the header");
  // The header is printable ASCII, and end_header stands alone on its line (assimp's reader
  // does not stop on anything else).
  for (size_t i = 0; i < body; ++i) {
    const unsigned char c = text[i];
    CASCADE_INPUT_CHECK(c == '\n' || c == '\r' || c == '\t' || (c >= 32 && c < 127),
                        name << ": PLY header holds a non-ASCII byte at offset " << i);
  }
  for (size_t i = header_end + 10; i < body; ++i)
    CASCADE_INPUT_CHECK(text[i] == ' ' || text[i] == '\r' || text[i] == '\t',
                        name << ": PLY header: end_header is followed by other text on its line");
  ++body;
  std::istringstream header(text.substr(0, header_end));
  std::string line;
  std::vector<Element> elements;
  bool have_format = false;
  Format format = Format::kAscii;
  int line_no = 0;
  while (std::getline(header, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string word;
    if (!(ls >> word) || word == "ply" || word == "comment" || word == "obj_info") continue;
    const std::string where = name + ": PLY header line " + std::to_string(line_no);
    if (word == "format") {
      std::string f;
      ls >> f;
      if (f == "ascii")
        format = Format::kAscii;
      else if (f == "binary_little_endian")
        format = Format::kBinaryLittle;
      else if (f == "binary_big_endian")
        format = Format::kBinaryBig;
      else
        throw InputError(where + ": unknown format '" + f + "'");
      have_format = true;
    } else if (word == "element") {
      Element e;
      CASCADE_INPUT_CHECK(ls >> e.name >> e.count && e.count >= 0,
                          where << ": expected 'element NAME COUNT'");
      elements.push_back(e);
    } else if (word == "property") {
      CASCADE_INPUT_CHECK(!elements.empty(), where << ": property before any element");
      Property p;
      std::string type;
      CASCADE_INPUT_CHECK(ls >> type, where << ": expected a property type");
      bool is_signed = false;
      if (type == "list") {
        std::string count_type, item_type;
        CASCADE_INPUT_CHECK(ls >> count_type >> item_type >> p.name,
                            where << ": expected 'property list COUNT_TYPE TYPE NAME'");
        p.is_list = true;
        bool count_signed = false;
        p.count_size = TypeSize(count_type, &p.count_float, &count_signed);
        p.size = TypeSize(item_type, &p.value_float, &p.value_signed);
        CASCADE_INPUT_CHECK(
            p.count_size > 0 && p.size > 0 && !p.count_float,
            where << ": unknown list types '" << count_type << " " << item_type << "'");
      } else {
        CASCADE_INPUT_CHECK(ls >> p.name, where << ": expected 'property TYPE NAME'");
        p.size = TypeSize(type, &p.value_float, &is_signed);
        p.value_signed = is_signed;
        CASCADE_INPUT_CHECK(p.size > 0, where << ": unknown property type '" << type << "'");
      }
      elements.back().properties.push_back(p);
    } else {
      throw InputError(where + ": unexpected '" + word + "'");
    }
  }
  CASCADE_INPUT_CHECK(have_format, name << ": PLY header has no format line");
  const Element* vertex = nullptr;
  const Element* face = nullptr;
  for (const Element& e : elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "face") face = &e;
  }
  CASCADE_INPUT_CHECK(vertex && vertex->count > 0, name << ": mesh has no vertices");
  CASCADE_INPUT_CHECK(face && face->count > 0, name << ": mesh has no faces");
  CASCADE_INPUT_CHECK(vertex->count <= kMaxMeshVertices && face->count <= kMaxMeshFaces,
                      name << ": mesh of " << vertex->count << " vertices and " << face->count
                           << " faces exceeds the limits (" << kMaxMeshVertices << " vertices, "
                           << kMaxMeshFaces << " faces)");
  int xyz = 0;
  for (const Property& p : vertex->properties)
    xyz += !p.is_list && (p.name == "x" || p.name == "y" || p.name == "z");
  CASCADE_INPUT_CHECK(xyz == 3, name << ": PLY vertex element needs properties x, y and z");
  bool has_indices = false;
  for (const Property& p : face->properties)
    has_indices =
        has_indices || (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index"));
  CASCADE_INPUT_CHECK(has_indices, name << ": PLY face element needs a vertex_indices list");

  // Body: every value, in order.
  Body reader(text, body, format, name);
  for (const Element& e : elements) {
    const bool is_face = &e == face;
    for (long long i = 0; i < e.count; ++i) {
      for (const Property& p : e.properties) {
        const std::string what =
            "element '" + e.name + "' " + std::to_string(i) + ", property '" + p.name + "'";
        if (!p.is_list) {
          reader.Next(p.size, p.value_float, p.value_signed, what);
          continue;
        }
        const double count = reader.Next(p.count_size, false, false, what);
        CASCADE_INPUT_CHECK(count >= 0 && count == std::floor(count) && count < 1e6,
                            name << ": bad list length " << count << " in " << what);
        const bool indices = is_face && (p.name == "vertex_indices" || p.name == "vertex_index");
        CASCADE_INPUT_CHECK(!indices || count >= 3, name << ": face " << i << " has " << count
                                                         << " vertex indices (at least 3 needed)");
        for (int k = 0; k < static_cast<int>(count); ++k) {
          const double v = reader.Next(p.size, p.value_float, p.value_signed, what);
          CASCADE_INPUT_CHECK(
              !indices || (v >= 0 && v < static_cast<double>(vertex->count) && v == std::floor(v)),
              name << ": face " << i << " has vertex index " << v << " out of range [0, "
                   << vertex->count << ")");
        }
      }
      reader.EndRecord("element '" + e.name + "' " + std::to_string(i));
    }
  }
}

}  // namespace cascade::io_internal
