// Atomic output: the target appears only on commit, a failed or abandoned
// write leaves neither a partial target nor a temporary behind; a directory
// is replaced as a whole, and an interrupted replacement is put back.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "test_util.h"

namespace sensvla {

TEST(AtomicFile, AppearsOnlyOnCommit) {
  testing::TempDir dir;
  std::string path = dir.file("out.bin");
  {
    AtomicFile out(path);
    out.write("hello", 5);
    EXPECT_FALSE(std::filesystem::exists(path));
    EXPECT_TRUE(std::filesystem::exists(out.temp_path()));
    out.commit();
  }
  EXPECT_EQ(testing::read_bytes(path), "hello");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST(AtomicFile, AbandonedWriteLeavesOldFileAndNoTemporary) {
  testing::TempDir dir;
  std::string path = dir.file("out.bin");
  write_file_atomic(path, "old");
  {
    AtomicFile out(path);
    out.write("new but unfinished", 18);
  }  // no commit: as if an exception unwound the writer
  EXPECT_EQ(testing::read_bytes(path), "old");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST(AtomicFile, UnwritableDirectoryIsBadInput) {
  try {
    AtomicFile out("/nonexistent-dir/x.bin");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.bin"), std::string::npos);
  }
}

namespace {
void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }
// Names in a directory, sorted.
std::vector<std::string> names_in(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}
}  // namespace

TEST(ReplaceDirAtomic, ReplacesTheWholeDirectory) {
  testing::TempDir root;
  const std::string out = root.file("out");
  replace_dir_atomic(out, [](const std::string& d) {
    write_text(d + "/a.txt", "1");
    write_text(d + "/b.txt", "1");
  });
  replace_dir_atomic(out, [](const std::string& d) { write_text(d + "/a.txt", "2"); });
  EXPECT_EQ(testing::read_bytes(out + "/a.txt"), "2");
  EXPECT_FALSE(std::filesystem::exists(out + "/b.txt")) << "a file of the previous directory survived";
  EXPECT_EQ(names_in(root.path()), std::vector<std::string>{"out"});
}

TEST(ReplaceDirAtomic, AFailingFillLeavesThePreviousDirectory) {
  testing::TempDir root;
  const std::string out = root.file("out");
  replace_dir_atomic(out, [](const std::string& d) { write_text(d + "/a.txt", "1"); });
  EXPECT_THROW(replace_dir_atomic(out,
                                  [](const std::string& d) {
                                    write_text(d + "/a.txt", "2");
                                    throw_bad_input("disk full");
                                  }),
               Error);
  EXPECT_EQ(testing::read_bytes(out + "/a.txt"), "1");
  EXPECT_EQ(names_in(root.path()), std::vector<std::string>{"out"});
}

TEST(ReplaceDirAtomic, RecoverPutsBackWhatACrashLeftAside) {
  testing::TempDir root;
  // Killed between the two renames: only .old-out and a stale staging directory.
  std::filesystem::create_directories(root.file(".old-out"));
  write_text(root.file(".old-out/a.txt"), "old");
  std::filesystem::create_directories(root.file(".staging-out"));
  recover_replaced_dir(root.file("out"));
  EXPECT_EQ(testing::read_bytes(root.file("out/a.txt")), "old");
  EXPECT_EQ(names_in(root.path()), std::vector<std::string>{"out"});
  // Killed after the second rename: the complete directory stays, .old-out goes.
  std::filesystem::create_directories(root.file(".old-out"));
  recover_replaced_dir(root.file("out"));
  EXPECT_EQ(testing::read_bytes(root.file("out/a.txt")), "old");
  EXPECT_EQ(names_in(root.path()), std::vector<std::string>{"out"});
  // The next replacement does the same before it starts.
  std::filesystem::rename(root.file("out"), root.file(".old-out"));
  replace_dir_atomic(root.file("out"), [](const std::string& d) { write_text(d + "/a.txt", "new"); });
  EXPECT_EQ(testing::read_bytes(root.file("out/a.txt")), "new");
  EXPECT_EQ(names_in(root.path()), std::vector<std::string>{"out"});
}

}  // namespace sensvla
