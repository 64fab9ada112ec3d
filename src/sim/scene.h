// Per-sequence scene generation from a seeded stream: a surface loading
// site (terrain, pile, dump target, berms, rocks) or an underground tunnel
// (random centreline, rough walls, junctions), with the places the
// operator needs (pile approach line, V-cycle reversal point, dump target).
#pragma once

#include <string>

#include "sim/rng.h"
#include "sim/world.h"

namespace sensvla::sim {

enum class Scenario { Loading, Driving };
const char* scenario_name(Scenario s);

struct LoadingSite {
  double approach_x = 0, approach_y = 0;  // start of the straight line into the pile
  double face_dir_x = 1, face_dir_y = 0;  // direction of that line (towards the pile)
  double pile_x = 0, pile_y = 0;
  int dump_side = 1;                      // +1: dump target to the left of the pile line
  int dump_box = 0;                       // index of the box the bucket empties into
  double dump_x = 0, dump_y = 0;          // dump target centre
  double dump_dir_x = 0, dump_dir_y = 1;  // final approach direction to it
  bool truck = false;
};

struct Scene {
  Scenario scenario = Scenario::Loading;
  World world;
  LoadingSite site;
  double start_x = 0, start_y = 0, start_yaw = 0;
};

// duration_s sizes the tunnel so that a typical operator reaches the exit.
Scene make_scene(Scenario scenario, Rng& rng, double duration_s);
Scene make_loading_scene(Rng& rng);
Scene make_tunnel_scene(Rng& rng, double duration_s);

}  // namespace sensvla::sim
