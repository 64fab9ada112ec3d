// Checkpoint directories of a training run (issue 10):
//   RUN_DIR/step-N/, RUN_DIR/last/, RUN_DIR/best/
// each written whole into a staging directory and then renamed into place,
// so a reader (or a resumed run after SIGKILL) sees either the previous
// complete directory or the new complete one. Renaming over a non-empty
// directory is impossible on POSIX, so a replacement goes
//   .staging-NAME -> (NAME -> .old-NAME) -> NAME, then .old-NAME removed;
// a crash between the two renames leaves .old-NAME, which
// recover_checkpoints() puts back. Torch-free.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace sensvla::train {

// Creates RUN_DIR/.staging-NAME (emptied first), calls fill(staging_path)
// to write the files, fsyncs them and the directory, and moves it to
// RUN_DIR/NAME. If fill throws, the staging directory is removed and
// nothing under NAME changes.
void write_checkpoint_dir(const std::string& run_dir, const std::string& name,
                          const std::function<void(const std::string& staging)>& fill);

// Copies a complete checkpoint directory to another name, the same way
// (last/ and best/ are copies of a step-N directory).
void copy_checkpoint_dir(const std::string& run_dir, const std::string& from, const std::string& to);

// Finishes or undoes interrupted replacements: .old-NAME without NAME is
// renamed back; leftover .staging-* directories are removed.
void recover_checkpoints(const std::string& run_dir);

// Step numbers of RUN_DIR/step-N directories, ascending.
std::vector<int64_t> step_checkpoints(const std::string& run_dir);
// Removes all but the newest `keep` step-N directories.
void prune_step_checkpoints(const std::string& run_dir, int keep);

}  // namespace sensvla::train
