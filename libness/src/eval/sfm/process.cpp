// SPDX-License-Identifier: MIT
// Internal: external programs through posix_spawnp (process.hpp).
#include "libness/src/eval/sfm/process.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>

#include "ness/error.hpp"

extern char** environ;

namespace ness::sfm {

int RunProcess(const std::vector<std::string>& argv, const std::string& log_path) {
  if (argv.empty()) throw InvalidArgument("RunProcess: empty command");
  {
    std::ofstream log(log_path, std::ios::app);
    if (!log) throw IoError("cannot open log file '" + log_path + "'");
    log << "\n$";
    for (const auto& a : argv) log << ' ' << a;
    log << '\n';
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw IoError(
        "cannot run '" + argv[0] + "': " + std::strerror(rc) +
        (rc == ENOENT ? " (is it installed? scripts/install_deps.sh installs colmap)" : ""));
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw IoError("waitpid failed for '" + argv[0] + "'");
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 255;
}

std::string TailOfFile(const std::string& path, int max_lines) {
  std::ifstream in(path);
  std::deque<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    lines.push_back(line);
    if (static_cast<int>(lines.size()) > max_lines) lines.pop_front();
  }
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

}  // namespace ness::sfm
