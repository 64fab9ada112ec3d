// Parsing of the ablation names used on the command line and in reports.
#include "policy/ablation.h"

#include "core/error.h"

namespace sensvla::policy {

Ablation parse_ablation(const std::string& name) {
  Ablation a;
  if (name == "no-cam") {
    a.no_cam = true;
  } else if (name == "no-bev") {
    a.no_bev = true;
  } else if (name == "no-state-hist") {
    a.no_state_hist = true;
  } else if (name != "full") {
    throw_bad_input("ablation: '" + name + "': expected full, no-cam, no-bev or no-state-hist");
  }
  return a;
}

}  // namespace sensvla::policy
