// Killing a run part-way, for the resume tests of the commands that
// checkpoint (train, pretrain-bev, pretrain-vision): start the command,
// wait until its saved state reaches a step, SIGKILL it.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "test_util.h"

namespace sensvla::testing {

// The integer at `pointer` (e.g. "/trainer/step") of the JSON file `path`;
// 0 while the file is absent, half-written or lacks it.
inline int64_t saved_step(const std::string& path, const std::string& pointer) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return 0;
  const auto j = nlohmann::json::parse(read_bytes(path), nullptr, false);
  const nlohmann::json::json_pointer p(pointer);
  if (j.is_discarded() || !j.contains(p) || !j[p].is_number_integer()) return 0;
  return j[p].get<int64_t>();
}

// Runs the shell command line `command` (its output discarded), polls the
// state file until saved_step(state, pointer) >= step or `timeout` passes,
// then SIGKILLs it. True when the process was killed; false when it had
// already ended by itself (a test then cannot test a resume).
inline bool run_killed_at_step(const std::string& command, const std::string& state, const std::string& pointer,
                               int64_t step, std::chrono::seconds timeout = std::chrono::seconds(300)) {
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + command + " >/dev/null 2>&1").c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (saved_step(state, pointer) < step && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFSIGNALED(status);
}

}  // namespace sensvla::testing
