// The outputs of `sensvla drive` in its --out directory:
//   closed_loop.json          drive.h's document
//   report.md                 per-episode and summary tables, pictures
//   episode_NNN_top.png       top-down trajectory over the site: the
//                             policy's route against the expert's from the
//                             same seed, fills, dumps and collisions marked
//   episode_NNN_commands.png  commanded and measured vx, articulation, boom
//                             and bucket rates over time, and the mode
//                             (0 nominal, 1 degraded, 2 stopping/stopped)
//                             with every transition marked
// Files are written atomically.
#pragma once

#include <string>

#include "closed_loop/drive.h"

namespace sensvla::loop {

void write_drive_outputs(const DriveResult& result, const std::string& out_dir);

// The report's markdown (without writing the pictures), for tests.
std::string drive_report_markdown(const DriveResult& result);

}  // namespace sensvla::loop
