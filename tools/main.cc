// cascade: detection and 6D pose estimation of texture-less objects in RGB-D images.
//
// Exit codes: 0 success, 2 bad usage or input (one line saying what and where), 1 internal
// failure.
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <exception>

#include "commands.h"
#include "core/errors.h"

namespace cascade::tools {

void AddCommonFlags(CLI::App* sub, CommonFlags* flags) {
  sub->add_option("--config", flags->config,
                  "YAML file with stage options (keys mirror the Options structs); "
                  "command-line flags override it");
  sub->add_option("--threads", flags->threads, "worker threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--seed", flags->seed, "random seed; the same seed gives the same output");
  sub->add_flag("--quiet", flags->quiet, "no progress bars or tables, only errors");
}

void ApplyCommonFlags(const CommonFlags& flags) {
  if (flags.threads > 0) omp_set_num_threads(flags.threads);
}

std::vector<CommandRegistration>& CommandRegistry() {
  static std::vector<CommandRegistration> registry;
  return registry;
}

}  // namespace cascade::tools

int main(int argc, char** argv) {
  CLI::App app{
      "cascade: detection and 6D pose estimation of texture-less objects in RGB-D images\n"
      "(sliding-window cascade with hashing, verification and PSO pose refinement)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "cascade 0.1.0");
  auto registry = cascade::tools::CommandRegistry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.order < b.order; });
  for (const auto& registration : registry) registration.setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const cascade::tools::CommandExit& e) {
    return e.code;
  } catch (const cascade::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
