// SPDX-License-Identifier: MIT
// Subcommand groups shared by several files (`ness eval ...`, `ness make-benchmark ...`).
#include "cli/commands.hpp"

namespace ness::cli {

CLI::App* GetOrAddGroup(CLI::App& parent, const std::string& name, const std::string& help) {
  for (CLI::App* sub : parent.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == name) return sub;
  }
  CLI::App* group = parent.add_subcommand(name, help);
  group->require_subcommand(1);
  return group;
}

}  // namespace ness::cli
