// The driver of a fuzz target when libFuzzer is not there (the GCC build that CI runs): replays
// every file of the given corpora, then, for --seconds, inputs made from them by a small seeded
// mutator (bit flips, interesting integers and tokens, insertions, cuts, splices). A finding
// aborts, as under libFuzzer.
//
//   fuzz_<target> [--seconds S] [--seed N] DIR_OR_FILE...
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

namespace fs = std::filesystem;
using Bytes = std::string;

constexpr size_t kMaxInput = 1 << 20;

Bytes ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void Collect(const fs::path& path, std::vector<Bytes>* corpus) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(path, ec))
      if (e.is_regular_file(ec)) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) corpus->push_back(ReadAll(f));
  } else if (fs::is_regular_file(path, ec)) {
    corpus->push_back(ReadAll(path));
  } else {
    std::fprintf(stderr, "%s: no such corpus file or folder\n", path.c_str());
    std::exit(2);
  }
}

const char* const kTokens[] = {"NaN", "nan",  "1e999",      "-1e999",     "inf",    "-1",   "0",
                               "-0",  "null", "[]",         "{}",         "\"",     ",",    ":",
                               "\n",  " ",    "4294967296", "2147483648", "1e-400", "0x10", "~",
                               "- ",  "[[",   "]]",         "\r\n",       "\\u0000"};
const uint64_t kIntegers[] = {0,          1,          0x7f,       0x80,
                              0xff,       0x7fff,     0x8000,     0xffff,
                              0x7fffffff, 0x80000000, 0xffffffff, 0xffffffffffffffffull,
                              1ull << 40};

class Mutator {
 public:
  explicit Mutator(uint64_t seed) : rng_(seed) {}

  Bytes Mutate(const std::vector<Bytes>& corpus) {
    Bytes b = corpus[Below(corpus.size())];
    const int n = 1 + static_cast<int>(Below(4));
    for (int i = 0; i < n; ++i) Step(&b, corpus);
    if (b.size() > kMaxInput) b.resize(kMaxInput);
    return b;
  }

 private:
  size_t Below(size_t n) { return n ? std::uniform_int_distribution<size_t>(0, n - 1)(rng_) : 0; }

  void Step(Bytes* b, const std::vector<Bytes>& corpus) {
    const size_t pos = Below(b->size() + 1);
    switch (Below(9)) {
      case 0:  // flip a bit
        if (!b->empty()) (*b)[Below(b->size())] ^= static_cast<char>(1 << Below(8));
        break;
      case 1:  // a random byte
        if (!b->empty()) (*b)[Below(b->size())] = static_cast<char>(Below(256));
        break;
      case 2:  // insert random bytes
        for (size_t k = 0, m = 1 + Below(8); k < m; ++k)
          b->insert(b->begin() + pos, static_cast<char>(Below(256)));
        break;
      case 3:  // erase a range
        if (pos < b->size()) b->erase(pos, 1 + Below(std::min<size_t>(64, b->size() - pos)));
        break;
      case 4:  // truncate
        b->resize(pos);
        break;
      case 5:  // duplicate a chunk
        if (pos < b->size()) {
          const Bytes chunk = b->substr(pos, 1 + Below(std::min<size_t>(256, b->size() - pos)));
          b->insert(Below(b->size() + 1), chunk);
        }
        break;
      case 6:  // a token
        b->insert(pos, kTokens[Below(std::size(kTokens))]);
        break;
      case 7: {  // overwrite with an interesting integer (little-endian, 1-8 bytes)
        const uint64_t v = kIntegers[Below(std::size(kIntegers))];
        const size_t width = size_t{1} << Below(4);
        for (size_t k = 0; k < width && pos + k < b->size(); ++k)
          (*b)[pos + k] = static_cast<char>((v >> (8 * k)) & 0xff);
        break;
      }
      default: {  // splice with another input
        const Bytes& other = corpus[Below(corpus.size())];
        const size_t from = Below(other.size() + 1);
        b->resize(pos);
        b->append(other, from, std::string::npos);
        break;
      }
    }
  }

  std::mt19937_64 rng_;
};

}  // namespace

int main(int argc, char** argv) {
  double seconds = 0.0;
  uint64_t seed = 1;
  std::vector<Bytes> corpus;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (arg == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      Collect(arg, &corpus);
    }
  }
  if (corpus.empty()) {
    std::fprintf(stderr, "usage: %s [--seconds S] [--seed N] DIR_OR_FILE...\n", argv[0]);
    return 2;
  }
  long long execs = 0;
  for (const Bytes& b : corpus) {
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(b.data()), b.size());
    ++execs;
  }
  Mutator mutator(seed);
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  // CASCADE_FUZZ_LAST=FILE keeps the input being run in FILE (to catch one that hangs).
  const char* last = std::getenv("CASCADE_FUZZ_LAST");
  while (elapsed() < seconds) {
    const Bytes b = mutator.Mutate(corpus);
    if (last) std::ofstream(last, std::ios::binary | std::ios::trunc) << b;
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(b.data()), b.size());
    ++execs;
  }
  std::printf("%zu corpus inputs, %lld executions in %.1f s, no finding\n", corpus.size(), execs,
              elapsed());
  return 0;
}
