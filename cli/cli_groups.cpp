// SPDX-License-Identifier: MIT
// Helpers shared by several commands: subcommand groups (`ness eval ...`, `ness make-benchmark
// ...`) and the default NeSS-ST model.
#include "ness/ness_model.hpp"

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

void DefaultModelFor(const std::string& detector, std::string* model) {
  if (detector == "ness-st" && model->empty()) *model = DefaultModelPath();
}

}  // namespace ness::cli
