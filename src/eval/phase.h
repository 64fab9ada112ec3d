// The operator phase of a sample, for the evaluation's per-phase errors
// (metrics.json diagnostics.phases), derived from the task prompt active at
// t0 rather than recorded: the simulator's expert switches its prompt the
// tick its phase changes (sim/operator.cpp, one prompt group per set of
// phases, three paraphrases each), and /task/prompt is latched and never
// dropped, so the prompt names the phase group exactly and every existing
// dataset already carries it. The price is granularity: the phases that
// share a prompt share a group.
//
//   group      operator phases (sim::Phase)       task group
//   load       approach, penetrate, fill          loading
//   carry      reverse_out, to_dump, dump         loading
//   return     back_off                           loading
//   drive      drive                              driving
//   stop       stop                               driving
//   reverse    reverse                            driving
//   arrived    arrived                            driving
//   unknown    a prompt none of the above uses ("" before the first prompt)
//
// The paraphrases are copied here (the simulator's table is private to its
// compilation unit); tests/eval/test_phase.cpp steps simulator sessions and
// checks that every prompt the expert gives maps to its phase's group, so
// the copy cannot drift silently. Torch-free.
#pragma once

#include <string>
#include <vector>

namespace sensvla::eval {

constexpr const char* kUnknownPhase = "unknown";

// The phase groups above in cycle order (without "unknown").
const std::vector<std::string>& phase_groups();
// The group of an operator phase by its sim::phase_name ("to_dump" -> "carry"); kUnknownPhase otherwise.
std::string phase_group_of(const std::string& operator_phase);
// "loading" | "driving" for a phase group; "" for kUnknownPhase or an unknown name.
std::string phase_task_group(const std::string& group);
// The group whose prompt this is (any paraphrase, any dump name); kUnknownPhase otherwise.
std::string phase_of_prompt(const std::string& prompt);

}  // namespace sensvla::eval
