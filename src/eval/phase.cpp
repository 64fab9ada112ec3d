// Phase groups from task prompts (see phase.h).
#include "eval/phase.h"

#include <array>
#include <utility>

namespace sensvla::eval {
namespace {

struct Group {
  const char* name;
  const char* task_group;
  std::vector<const char*> phases;      // sim::phase_name of its members
  std::array<const char*, 3> prompts;  // "@" stands for the dump's name (truck, hopper, ...)
};

const std::vector<Group>& groups() {
  static const std::vector<Group> table = {
      {"load", "loading", {"approach", "penetrate", "fill"},
       {"Load material from the pile and dump it into the @", "Fill the bucket at the pile face and empty it into the @",
        "Take a bucket of material from the pile and load the @"}},
      {"carry", "loading", {"reverse_out", "to_dump", "dump"},
       {"Dump the load into the @", "Drive to the @ and empty the bucket", "Carry the material to the @ and dump it"}},
      {"return", "loading", {"back_off"},
       {"Go back to the pile for the next bucket", "Return to the pile face", "Back away and head to the pile again"}},
      {"drive", "driving", {"drive"}, {"Drive through the tunnel to the exit", "Follow the tunnel to the portal", "Drive out of the tunnel"}},
      {"stop", "driving", {"stop"}, {"Stop and wait", "Hold position for a moment", "Stop the machine"}},
      {"reverse", "driving", {"reverse"}, {"Back up a few metres", "Reverse a short distance", "Move back slowly"}},
      {"arrived", "driving", {"arrived"}, {"Stay at the tunnel exit", "Wait at the portal", "Park at the exit"}},
  };
  return table;
}

// Whether `text` is `pattern` with its one "@" (if any) replaced by a non-empty word.
bool matches(const std::string& text, const std::string& pattern) {
  const auto at = pattern.find('@');
  if (at == std::string::npos) return text == pattern;
  const std::string head = pattern.substr(0, at), tail = pattern.substr(at + 1);
  return text.size() > head.size() + tail.size() && text.compare(0, head.size(), head) == 0 &&
         text.compare(text.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

const std::vector<std::string>& phase_groups() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& g : groups()) out.push_back(g.name);
    return out;
  }();
  return names;
}

std::string phase_group_of(const std::string& operator_phase) {
  for (const auto& g : groups())
    for (const char* p : g.phases)
      if (operator_phase == p) return g.name;
  return kUnknownPhase;
}

std::string phase_task_group(const std::string& group) {
  for (const auto& g : groups())
    if (group == g.name) return g.task_group;
  return "";
}

std::string phase_of_prompt(const std::string& prompt) {
  for (const auto& g : groups())
    for (const char* p : g.prompts)
      if (matches(prompt, p)) return g.name;
  return kUnknownPhase;
}

}  // namespace sensvla::eval
