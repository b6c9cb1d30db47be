// Subcommands of the `cascade` binary. Each lives in its own cmd_<name>.cc and registers
// itself with CASCADE_REGISTER_COMMAND, so adding a subcommand touches no other file.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace cascade::tools {

// Flags every subcommand has (ARCHITECTURE.md, CLI contract).
struct CommonFlags {
  std::string config;  // YAML file whose keys mirror the Options structs
  int threads = 0;     // 0 = all cores
  unsigned seed = 1;
  bool quiet = false;
};

// Adds --config, --threads, --seed and --quiet to `sub`.
void AddCommonFlags(CLI::App* sub, CommonFlags* flags);
// Applies --threads; call first in a subcommand's callback.
void ApplyCommonFlags(const CommonFlags& flags);

// A registration adds one subcommand (with its options and callback) to the app. The
// callback throws InputError for bad input; main() turns it into exit code 2.
using CommandSetup = std::function<void(CLI::App& app)>;
struct CommandRegistration {
  int order;  // position in `cascade --help`
  CommandSetup setup;
};
std::vector<CommandRegistration>& CommandRegistry();

// Thrown by a subcommand that ran to the end but reports its outcome in the exit code
// (cascade inspect --strict); main() returns `code`.
struct CommandExit {
  int code = 0;
};

struct CommandRegistrar {
  CommandRegistrar(int order, CommandSetup setup) {
    CommandRegistry().push_back({order, std::move(setup)});
  }
};

}  // namespace cascade::tools

// In a cmd_<name>.cc: CASCADE_REGISTER_COMMAND(name, order) { ... sets up app.add_subcommand ... }
#define CASCADE_REGISTER_COMMAND(name, order)                                                 \
  static void RegisterCommand_##name(CLI::App& app);                                          \
  static ::cascade::tools::CommandRegistrar command_registrar_##name(order,                   \
                                                                     RegisterCommand_##name); \
  static void RegisterCommand_##name(CLI::App& app)
