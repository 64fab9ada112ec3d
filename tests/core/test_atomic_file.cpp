// Atomic output: the target appears only on commit, a failed or abandoned
// write leaves neither a partial target nor a temporary behind.
#include <gtest/gtest.h>

#include <filesystem>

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

}  // namespace sensvla
