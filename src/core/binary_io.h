// Binary containers of the project's own files (the template DB, the template pyramid): a
// payload written field by field (BinaryWriter), read back with bounds checks (BinaryReader), a
// 64-bit FNV-1a checksum, the atomic write of magic, version, payload and checksum
// (WriteBinaryFile) and its checked read (ReadBinaryFile), and the camera's serialisation.
//
// Container layout (little-endian): 8-byte magic, uint32 format version, uint32 0, uint64
// payload size, the payload, uint64 FNV-1a checksum of the payload.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <future>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "core/camera.h"
#include "core/errors.h"

namespace cascade {

// 64-bit FNV-1a.
uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash = 0xcbf29ce484222325ull);
// A checksum of four independent 64-bit lanes over 8-byte words (multiply, rotate, xor), the
// tail by FNV-1a: the same corruption cover as a word hash at several GB/s, for payloads that
// are read in place (BinaryFormat::word_checksum).
uint64_t WordChecksum64(const void* data, size_t size);

// Bytes of the container header: magic, version, reserved, payload size.
inline constexpr size_t kBinaryHeaderSize = 8 + 4 + 4 + 8;

class BinaryWriter {
 public:
  template <typename T>
  void Pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    buf_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void Bytes(const void* data, size_t n) { buf_.append(static_cast<const char*>(data), n); }
  void String(const std::string& s) {
    Pod<uint32_t>(static_cast<uint32_t>(s.size()));
    Bytes(s.data(), s.size());
  }
  template <typename T>
  void Vector(const std::vector<T>& v) {
    Pod<uint64_t>(v.size());
    if (!v.empty()) Bytes(v.data(), v.size() * sizeof(T));
  }
  void Matrix3(const Eigen::Matrix3d& m) {
    for (int i = 0; i < 9; ++i) Pod<double>(m(i / 3, i % 3));
  }
  void Vector3(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) Pod<double>(v[i]);
  }
  // Zero bytes until the payload offset is a multiple of `alignment` in the file (the payload
  // starts after the kBinaryHeaderSize-byte header).
  void Align(size_t alignment) {
    while ((kBinaryHeaderSize + buf_.size()) % alignment != 0) buf_.push_back('\0');
  }
  std::string& buffer() { return buf_; }

 private:
  std::string buf_;
};

// Reads a payload; every read past its end, and every array longer than `max_count` or than
// the bytes left, throws InputError "<file>: corrupted <kind> (...)".
class BinaryReader {
 public:
  BinaryReader(const char* data, size_t size, std::string file, std::string kind)
      : data_(data), size_(size), file_(std::move(file)), kind_(std::move(kind)) {}
  template <typename T>
  T Pod() {
    T v;
    Need(sizeof(T));
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string String() {
    const uint32_t n = Pod<uint32_t>();
    Need(n);
    std::string s(data_ + pos_, n);
    pos_ += n;
    return s;
  }
  template <typename T>
  std::vector<T> Vector(uint64_t max_count = std::numeric_limits<uint64_t>::max()) {
    const uint64_t n = Pod<uint64_t>();
    if (n > max_count || n > (size_ - pos_) / sizeof(T)) Fail("array length out of range");
    std::vector<T> v(n);
    if (n) std::memcpy(v.data(), data_ + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return v;
  }
  Eigen::Matrix3d Matrix3() {
    Eigen::Matrix3d m;
    for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = Pod<double>();
    return m;
  }
  Eigen::Vector3d Vector3() {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = Pod<double>();
    return v;
  }
  void Skip(size_t n) {
    Need(n);
    pos_ += n;
  }
  // Skips the writer's Align padding.
  void Align(size_t alignment) {
    while ((kBinaryHeaderSize + pos_) % alignment != 0) Skip(1);
  }
  // `n` elements of T stored in place at the current position (which must be aligned for T in
  // memory), not copied: valid while the payload is.
  template <typename T>
  const T* View(uint64_t n) {
    static_assert(std::is_trivially_destructible_v<T>);
    if (n > (size_ - pos_) / sizeof(T)) Fail("array length out of range");
    const char* p = data_ + pos_;
    if (reinterpret_cast<uintptr_t>(p) % alignof(T) != 0) Fail("array not aligned");
    pos_ += n * sizeof(T);
    return reinterpret_cast<const T*>(p);
  }
  size_t position() const { return pos_; }
  bool AtEnd() const { return pos_ == size_; }
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(file_ + ": corrupted " + kind_ + " (" + what + ")");
  }

 private:
  void Need(size_t n) const {
    if (n > size_ - pos_) Fail("payload ends early");
  }
  const char* data_;
  size_t size_;
  size_t pos_ = 0;
  std::string file_;
  std::string kind_;
};

// One container format: the magic and version checked on reading, and how errors name the file.
struct BinaryFormat {
  const char* magic = "";       // 8 bytes
  uint32_t version = 0;         // the version this build writes and reads
  const char* kind = "";        // names the file in errors: "template DB"
  const char* written_by = "";  // the wrong-magic hint: "`cascade train`"
  const char* remedy = "";      // for another version: "retrain it with `cascade train`"
  bool word_checksum = false;   // WordChecksum64 instead of Fnv1a64
};

// Writes the container (header, payload, checksum) to a temporary file beside `path` and renames
// it into place, so a failed write never leaves a truncated file.
void WriteBinaryFile(const std::filesystem::path& path, const BinaryFormat& format,
                     const std::string& payload);

// The checked payload of a container file, mapped read-only (pre-faulted in one go) rather than
// copied; it stays valid while this object lives.
class BinaryPayload {
 public:
  ~BinaryPayload();
  BinaryPayload(BinaryPayload&& other) noexcept;
  BinaryPayload& operator=(BinaryPayload&&) = delete;
  BinaryPayload(const BinaryPayload&) = delete;
  BinaryPayload& operator=(const BinaryPayload&) = delete;

  const char* data() const { return data_; }
  size_t size() const { return size_; }
  // A reader over the payload whose errors name the file and its kind.
  BinaryReader Reader() const { return BinaryReader(data_, size_, file_, kind_); }

 private:
  friend BinaryPayload ReadBinaryFile(const std::filesystem::path& path, const BinaryFormat& format,
                                      bool verify_checksum);
  friend class PendingChecksum;
  // Owns `mapped` (munmap); the payload is the whole mapping until ReadBinaryFile narrows it.
  BinaryPayload(std::string file, std::string kind, void* mapped, size_t mapped_size);

  std::string file_;
  std::string kind_;
  void* mapped_ = nullptr;
  size_t mapped_size_ = 0;
  const char* data_ = nullptr;
  size_t size_ = 0;
};

// Reads a container written by WriteBinaryFile. Throws InputError naming the file when it is
// missing or unreadable, not of this format (magic), of another format version, truncated, longer
// than the header says or corrupted (checksum). With verify_checksum false the checksum is left to
// a PendingChecksum.
BinaryPayload ReadBinaryFile(const std::filesystem::path& path, const BinaryFormat& format,
                             bool verify_checksum = true);

// The payload's checksum computed on a thread of its own while the caller parses the payload (a
// large template DB's checksum takes as long as its parsing). Verify() waits for it and throws
// ReadBinaryFile's InputError when it does not match; the destructor waits as well.
class PendingChecksum {
 public:
  PendingChecksum(std::shared_ptr<const BinaryPayload> payload, const BinaryFormat& format);
  ~PendingChecksum();
  PendingChecksum(const PendingChecksum&) = delete;
  PendingChecksum& operator=(const PendingChecksum&) = delete;
  void Verify();

 private:
  std::shared_ptr<const BinaryPayload> payload_;
  std::future<bool> matches_;
  bool verified_ = false;
};

// The camera (intrinsics, image size, depth scale) as stored in the containers.
void WriteCamera(BinaryWriter& w, const Camera& camera);
Camera ReadCamera(BinaryReader& r);

}  // namespace cascade
