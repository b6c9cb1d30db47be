#include "io/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "core/errors.h"

namespace cascade {

struct Config::Impl {
  std::string name;
  YAML::Node root;
  mutable std::set<std::string> used;  // full key paths asked for

  // The node at a dotted path, or an undefined node. Looked up through const nodes only, so
  // nothing is ever inserted into the tree.
  YAML::Node Find(const std::string& path) const {
    std::vector<std::string> parts;
    std::stringstream ss(path);
    std::string part;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    return FindIn(root, parts, 0);
  }
  static YAML::Node FindIn(const YAML::Node& node, const std::vector<std::string>& parts,
                           size_t i) {
    if (i == parts.size()) return node;
    if (!node || !node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node child = node[parts[i]];
    return FindIn(child, parts, i + 1);
  }
};

namespace {

std::string Join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

// A configuration has a few hundred keys; YAML aliases can repeat a subtree exponentially often
// ("a1: {x: *a0, y: *a0}", ...), so the walk stops at this many.
constexpr size_t kMaxConfigKeys = 10000;
// The configuration's sections nest three levels deep; an alias can make a node its own
// descendant, which would nest without end.
constexpr int kMaxConfigDepth = 32;

void CollectLeaves(const YAML::Node& node, const std::string& prefix, const std::string& file,
                   std::vector<std::string>* out, size_t* visited, int depth = 0) {
  CASCADE_INPUT_CHECK(
      ++*visited <= kMaxConfigKeys,
      file << ": more than " << kMaxConfigKeys << " keys (aliases that repeat a subtree?)");
  CASCADE_INPUT_CHECK(depth <= kMaxConfigDepth,
                      file << ": keys nested deeper than " << kMaxConfigDepth << " levels under '"
                           << prefix.substr(0, 80) << "...' (an alias inside itself?)");
  if (node.IsMap()) {
    for (const auto& kv : node) {
      // A key must be a plain name (YAML also allows lists and maps as keys: "? [a, b]").
      CASCADE_INPUT_CHECK(kv.first.IsScalar(), file << ": a key under '"
                                                    << (prefix.empty() ? "<top>" : prefix)
                                                    << "' is not a plain name");
      CollectLeaves(kv.second, Join(prefix, kv.first.Scalar()), file, out, visited, depth + 1);
    }
  } else if (!prefix.empty()) {
    out->push_back(prefix);
  }
}

template <typename T>
T Convert(const YAML::Node& node, const std::string& file, const std::string& path,
          const char* expected) {
  try {
    if (!node.IsScalar()) throw YAML::Exception(YAML::Mark::null_mark(), "not a scalar");
    return node.as<T>();
  } catch (const YAML::Exception&) {
    std::ostringstream msg;
    msg << file << ": key '" << path << "': expected " << expected;
    if (node.IsScalar()) msg << ", got '" << node.Scalar() << "'";
    throw InputError(msg.str());
  }
}

}  // namespace

Config::Config() : impl_(std::make_shared<Impl>()) { impl_->name = "<defaults>"; }
Config::~Config() = default;
Config::Config(Config&&) noexcept = default;
Config& Config::operator=(Config&&) noexcept = default;

Config Config::Load(const std::filesystem::path& path) {
  CASCADE_INPUT_CHECK(std::filesystem::is_regular_file(path), path.string()
                                                                  << ": config file not found");
  Config config;
  config.impl_->name = path.string();
  try {
    config.impl_->root = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw InputError(path.string() + ": malformed YAML: " + e.what());
  }
  CASCADE_INPUT_CHECK(
      !config.impl_->root || config.impl_->root.IsNull() || config.impl_->root.IsMap(),
      path.string() << ": expected a mapping of sections at the top level");
  return config;
}

Config Config::FromString(const std::string& yaml, const std::string& name) {
  Config config;
  config.impl_->name = name;
  try {
    config.impl_->root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw InputError(name + ": malformed YAML: " + e.what());
  }
  CASCADE_INPUT_CHECK(
      !config.impl_->root || config.impl_->root.IsNull() || config.impl_->root.IsMap(),
      name << ": expected a mapping of sections at the top level");
  return config;
}

const std::string& Config::name() const { return impl_->name; }

ConfigSection Config::Section(const std::string& name) const {
  const YAML::Node node = impl_->Find(name);
  CASCADE_INPUT_CHECK(!node || node.IsNull() || node.IsMap(),
                      impl_->name << ": key '" << name << "': expected a mapping of options");
  return ConfigSection(impl_, name);
}

void Config::CheckAllKeysUsed() const {
  std::vector<std::string> leaves;
  if (impl_->root && impl_->root.IsMap()) {
    size_t visited = 0;
    CollectLeaves(impl_->root, "", impl_->name, &leaves, &visited);
  }
  std::vector<std::string> unknown;
  for (const std::string& leaf : leaves)
    if (!impl_->used.count(leaf)) unknown.push_back(leaf);
  if (unknown.empty()) return;
  std::ostringstream msg;
  msg << impl_->name << ": unknown key" << (unknown.size() > 1 ? "s" : "") << " ";
  for (size_t i = 0; i < unknown.size(); ++i) msg << (i ? ", '" : "'") << unknown[i] << "'";
  throw InputError(msg.str());
}

ConfigSection::ConfigSection(std::shared_ptr<Config::Impl> impl, std::string prefix)
    : impl_(std::move(impl)), prefix_(std::move(prefix)) {}

std::string ConfigSection::Path(const std::string& key) const { return Join(prefix_, key); }

bool ConfigSection::Has(const std::string& key) const {
  const YAML::Node node = impl_->Find(Path(key));
  return node && !node.IsNull();
}

ConfigSection ConfigSection::Section(const std::string& name) const {
  const YAML::Node node = impl_->Find(Path(name));
  CASCADE_INPUT_CHECK(!node || node.IsNull() || node.IsMap(),
                      impl_->name << ": key '" << Path(name) << "': expected a mapping of options");
  return ConfigSection(impl_, Path(name));
}

#define CASCADE_CONFIG_GET(Type, expected)                             \
  void ConfigSection::Get(const std::string& key, Type* value) const { \
    const std::string path = Path(key);                                \
    const YAML::Node node = impl_->Find(path);                         \
    if (!node || node.IsNull()) return;                                \
    impl_->used.insert(path);                                          \
    *value = Convert<Type>(node, impl_->name, path, expected);         \
  }

CASCADE_CONFIG_GET(int, "an integer")
CASCADE_CONFIG_GET(bool, "true or false")
CASCADE_CONFIG_GET(std::string, "a string")
#undef CASCADE_CONFIG_GET

void ConfigSection::Get(const std::string& key, unsigned* value) const {
  long long v = *value;
  const std::string path = Path(key);
  const YAML::Node node = impl_->Find(path);
  if (!node || node.IsNull()) return;
  impl_->used.insert(path);
  v = Convert<long long>(node, impl_->name, path, "a non-negative integer");
  CASCADE_INPUT_CHECK(
      v >= 0, impl_->name << ": key '" << path << "': expected a non-negative integer, got " << v);
  *value = static_cast<unsigned>(v);
}

void ConfigSection::Get(const std::string& key, double* value) const {
  const std::string path = Path(key);
  const YAML::Node node = impl_->Find(path);
  if (!node || node.IsNull()) return;
  impl_->used.insert(path);
  const double v = Convert<double>(node, impl_->name, path, "a number");
  CASCADE_INPUT_CHECK(std::isfinite(v),
                      impl_->name << ": key '" << path << "': expected a finite number");
  *value = v;
}

void ConfigSection::Get(const std::string& key, float* value) const {
  double v = *value;
  Get(key, &v);
  *value = static_cast<float>(v);
}

void ConfigSection::GetDegrees(const std::string& key, double* radians) const {
  double degrees = *radians * 180.0 / M_PI;
  Get(key, &degrees);
  *radians = degrees * M_PI / 180.0;
}

template <typename T>
void ConfigSection::GetList(const std::string& key, std::vector<T>* value,
                            const char* expected) const {
  const std::string path = Path(key);
  const std::shared_ptr<Config::Impl>& impl = impl_;
  const YAML::Node node = impl->Find(path);
  if (!node || node.IsNull()) return;
  impl->used.insert(path);
  CASCADE_INPUT_CHECK(node.IsSequence(),
                      impl->name << ": key '" << path << "': expected a list of " << expected);
  std::vector<T> out;
  for (size_t i = 0; i < node.size(); ++i)
    out.push_back(Convert<T>(node[i], impl->name, path + "[" + std::to_string(i) + "]", expected));
  *value = std::move(out);
}

void ConfigSection::Get(const std::string& key, std::vector<int>* value) const {
  GetList(key, value, "integers");
}

void ConfigSection::Get(const std::string& key, std::vector<double>* value) const {
  GetList(key, value, "numbers");
}

}  // namespace cascade
