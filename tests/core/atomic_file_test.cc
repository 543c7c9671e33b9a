#include "engine/core/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/core/error.h"

namespace cairn {
namespace {

std::filesystem::path TempDir() {
  auto dir = std::filesystem::path(CAIRN_BINARY_DIR) / "tmp" /
             ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(AtomicFile, WritesAndReplacesLeavingNoTemporary) {
  const auto dir = TempDir();
  const auto path = dir / "project.json";
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  EXPECT_EQ(ReadFile(path), "second");
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1) << "a temporary file was left behind";
}

TEST(AtomicFile, FailedWriteNamesThePathAndKeepsTheOldFile) {
  const auto dir = TempDir();
  const auto path = dir / "missing-folder" / "project.json";
  try {
    WriteFileAtomically(path, "x");
    FAIL() << "wrote into a folder that does not exist";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              path.string() + ": cannot write (No such file or directory)");
  }
  // A folder in the way of the rename: the write fails, nothing is damaged.
  const auto blocked = dir / "blocked";
  std::filesystem::create_directories(blocked / "child");
  EXPECT_THROW(WriteFileAtomically(blocked, "x"), InputError);
  EXPECT_TRUE(std::filesystem::is_directory(blocked / "child"));
}

TEST(AtomicFile, ReadingAMissingFileNamesIt) {
  try {
    ReadFile("/no/such/file.json");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              "/no/such/file.json: cannot read (no such file or not readable)");
  }
}

}  // namespace
}  // namespace cairn
