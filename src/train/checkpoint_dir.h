// Checkpoint directories of a training run (issue 10):
//   RUN_DIR/step-N/, RUN_DIR/last/, RUN_DIR/best/
// each replaced as a whole by core's replace_dir_atomic() (atomic_file.h),
// so a reader (or a resumed run after SIGKILL) sees either the previous
// complete directory or the new complete one; recover_checkpoints() puts
// back what a crash between its two renames left aside. Torch-free.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace sensvla::train {

// Creates RUN_DIR if needed and replaces RUN_DIR/NAME with what
// fill(staging_path) writes (replace_dir_atomic). If fill throws, nothing
// under NAME changes.
void write_checkpoint_dir(const std::string& run_dir, const std::string& name,
                          const std::function<void(const std::string& staging)>& fill);

// Copies a complete checkpoint directory to another name, the same way
// (last/ and best/ are copies of a step-N directory).
void copy_checkpoint_dir(const std::string& run_dir, const std::string& from, const std::string& to);

// Finishes or undoes every interrupted replacement in RUN_DIR
// (recover_replaced_dir of each .old-NAME and .staging-NAME).
void recover_checkpoints(const std::string& run_dir);

// Step numbers of RUN_DIR/step-N directories, ascending.
std::vector<int64_t> step_checkpoints(const std::string& run_dir);
// Removes all but the newest `keep` step-N directories.
void prune_step_checkpoints(const std::string& run_dir, int keep);

}  // namespace sensvla::train
