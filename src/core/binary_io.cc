#include "core/binary_io.h"

#include <unistd.h>

#include <fstream>

namespace cascade {

uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ull;
  }
  return hash;
}

void WriteBinaryContainer(const std::filesystem::path& path, const char (&magic)[8],
                          uint32_t version, const std::string& payload, const std::string& kind) {
  namespace fs = std::filesystem;
  std::string header(magic, 8);
  auto append = [&](const auto& v) { header.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  append(version);
  append(uint32_t{0});
  append(static_cast<uint64_t>(payload.size()));
  const uint64_t checksum = Fnv1a64(payload.data(), payload.size());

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

}  // namespace cascade
