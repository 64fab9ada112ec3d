// SIGINT / SIGTERM → a stop flag, for the commands that run until told to
// stop (bridge, record, and later serve): the handler only sets an atomic
// flag, which the command's loop polls and then shuts down cleanly (a
// recorder closes its file, a node publishes its final stop command).
// While a StopOnSignal lives, the two signals set its flag instead of
// killing the process; its destruction restores the previous handlers.
// One at a time per process.
#pragma once

#include <atomic>
#include <csignal>

namespace sensvla::dds {

class StopOnSignal {
 public:
  StopOnSignal();
  ~StopOnSignal();
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;

  const std::atomic<bool>& flag() const;
  bool requested() const { return flag().load(std::memory_order_relaxed); }
  int signal() const;  // the signal that set it, 0 if none

 private:
  struct sigaction previous_int_ {}, previous_term_ {};
};

}  // namespace sensvla::dds
