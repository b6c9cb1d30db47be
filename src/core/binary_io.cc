#include "core/binary_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <system_error>

namespace cascade {
namespace fs = std::filesystem;

uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ull;
  }
  return hash;
}

uint64_t WordChecksum64(const void* data, size_t size) {
  constexpr uint64_t kMul = 0x9e3779b97f4a7c15ull, kMix = 0xc2b2ae3d27d4eb4full;
  const auto* p = static_cast<const uint8_t*>(data);
  uint64_t lane[4] = {0x243f6a8885a308d3ull, 0x13198a2e03707344ull, 0xa4093822299f31d0ull,
                      0x082efa98ec4e6c89ull};
  size_t i = 0;
  for (; i + 32 <= size; i += 32) {
    for (int k = 0; k < 4; ++k) {
      uint64_t w;
      std::memcpy(&w, p + i + 8 * k, 8);
      const uint64_t x = lane[k] + w * kMix;
      lane[k] = ((x << 31) | (x >> 33)) * kMul;
    }
  }
  uint64_t h = size;
  for (int k = 0; k < 4; ++k) {
    h ^= lane[k];
    h = ((h << 27) | (h >> 37)) * kMul + kMix;
  }
  return Fnv1a64(p + i, size - i, h);
}

void WriteBinaryFile(const fs::path& path, const BinaryFormat& format, const std::string& payload) {
  const std::string kind = format.kind;
  std::string header(format.magic, 8);
  auto append = [&](const auto& v) { header.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  append(format.version);
  append(uint32_t{0});
  append(static_cast<uint64_t>(payload.size()));
  const uint64_t checksum = format.word_checksum ? WordChecksum64(payload.data(), payload.size())
                                                 : Fnv1a64(payload.data(), payload.size());

  fs::path tmp = path;
  tmp += ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    CASCADE_INPUT_CHECK(out.good(), path.string() << ": cannot write the " << kind);
    out.write(header.data(), header.size());
    out.write(payload.data(), payload.size());
    out.write(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
    out.close();
    if (!out.good()) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InputError(path.string() + ": writing the " + kind + " failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot rename the temporary " + kind + " into place");
  }
}

BinaryPayload::BinaryPayload(std::string file, std::string kind, void* mapped, size_t mapped_size)
    : file_(std::move(file)),
      kind_(std::move(kind)),
      mapped_(mapped),
      mapped_size_(mapped_size),
      data_(static_cast<const char*>(mapped)),
      size_(mapped_size) {}

BinaryPayload::~BinaryPayload() {
  if (mapped_ != nullptr) ::munmap(mapped_, mapped_size_);
}

BinaryPayload::BinaryPayload(BinaryPayload&& o) noexcept
    : file_(std::move(o.file_)),
      kind_(std::move(o.kind_)),
      mapped_(o.mapped_),
      mapped_size_(o.mapped_size_),
      data_(o.data_),
      size_(o.size_) {
  o.mapped_ = nullptr;
  o.data_ = nullptr;
  o.size_ = 0;
}

namespace {

// Whether the checksum stored after the payload [data, data + size) is the payload's.
bool ChecksumMatches(const char* data, size_t size, const BinaryFormat& format) {
  uint64_t stored;
  std::memcpy(&stored, data + size, 8);
  const uint64_t computed = format.word_checksum ? WordChecksum64(data, size) : Fnv1a64(data, size);
  return computed == stored;
}

// Maps a whole regular file read-only; nullptr for an empty one.
void* MapFile(const std::string& name, const std::string& kind, size_t* size) {
  const int fd = ::open(name.c_str(), O_RDONLY);
  CASCADE_INPUT_CHECK(fd >= 0, name << ": cannot open the " << kind << " (missing or unreadable)");
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(name + ": cannot read the " + kind + " (not a regular file)");
  }
  *size = static_cast<size_t>(st.st_size);
  void* mapped =
      *size > 0 ? ::mmap(nullptr, *size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0) : nullptr;
  ::close(fd);
  CASCADE_INPUT_CHECK(mapped != MAP_FAILED, name << ": cannot map the " << kind);
  return mapped;
}

}  // namespace

BinaryPayload ReadBinaryFile(const fs::path& path, const BinaryFormat& format,
                             bool verify_checksum) {
  const std::string name = path.string();
  const std::string kind = format.kind;
  size_t size = 0;
  void* mapped = MapFile(name, kind, &size);
  // From here on `file` owns the mapping (and unmaps it when a check throws).
  BinaryPayload file(name, kind, mapped, size);
  const char* data = static_cast<const char*>(mapped);
  const bool magic_prefix =
      size > 0 && std::memcmp(data, format.magic, std::min<size_t>(size, 8)) == 0;
  CASCADE_INPUT_CHECK(magic_prefix, name << ": not a " << kind
                                         << " (wrong magic number; expected a file written by "
                                         << format.written_by << ")");
  const size_t header = kBinaryHeaderSize;
  CASCADE_INPUT_CHECK(size >= header, name << ": truncated " << kind << " (" << size
                                           << " bytes, shorter than the " << header
                                           << "-byte header)");
  uint32_t version;
  uint64_t payload_size;
  std::memcpy(&version, data + 8, 4);
  std::memcpy(&payload_size, data + 16, 8);
  CASCADE_INPUT_CHECK(version == format.version, name << ": " << kind << " format version "
                                                      << version << ", this build reads version "
                                                      << format.version << "; " << format.remedy);
  CASCADE_INPUT_CHECK(payload_size <= size && size >= header + payload_size + 8,
                      name << ": truncated " << kind << " (" << size << " bytes, the header says "
                           << header + payload_size + 8 << ")");
  CASCADE_INPUT_CHECK(size == header + payload_size + 8,
                      name << ": corrupted " << kind << " (" << size - (header + payload_size + 8)
                           << " bytes after the end of the " << kind << ")");
  file.data_ += header;
  file.size_ = payload_size;
  if (verify_checksum) {
    CASCADE_INPUT_CHECK(ChecksumMatches(file.data_, payload_size, format),
                        name << ": corrupted " << kind << " (checksum mismatch)");
  }
  return file;
}

PendingChecksum::PendingChecksum(std::shared_ptr<const BinaryPayload> payload,
                                 const BinaryFormat& format)
    : payload_(std::move(payload)) {
  const char* data = payload_->data();
  const size_t size = payload_->size();
  const BinaryFormat f = format;
  auto check = [data, size, f] { return ChecksumMatches(data, size, f); };
  try {
    matches_ = std::async(std::launch::async, check);
  } catch (const std::system_error&) {
    matches_ = std::async(std::launch::deferred, check);  // no thread to spare: in Verify()
  }
}

PendingChecksum::~PendingChecksum() {
  if (matches_.valid()) matches_.wait();
}

void PendingChecksum::Verify() {
  if (verified_) return;
  const bool matches = matches_.get();
  verified_ = true;
  CASCADE_INPUT_CHECK(
      matches, payload_->file_ << ": corrupted " << payload_->kind_ << " (checksum mismatch)");
}

void WriteCamera(BinaryWriter& w, const Camera& c) {
  for (double x : {c.fx(), c.fy(), c.cx(), c.cy(), c.depth_scale}) w.Pod<double>(x);
  w.Pod<int32_t>(c.width);
  w.Pod<int32_t>(c.height);
}

Camera ReadCamera(BinaryReader& r) {
  const double fx = r.Pod<double>(), fy = r.Pod<double>(), cx = r.Pod<double>(),
               cy = r.Pod<double>(), scale = r.Pod<double>();
  const int width = r.Pod<int32_t>(), height = r.Pod<int32_t>();
  return Camera(fx, fy, cx, cy, width, height, scale);
}

}  // namespace cascade
