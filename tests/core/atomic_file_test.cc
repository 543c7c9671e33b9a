#include "engine/core/atomic_file.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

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

// A writer killed at any moment leaves the old file or the new one, whole:
// a child process rewrites one 8 MiB file over and over, alternating two
// contents, and is killed with SIGKILL at 25 seeded moments.
TEST(AtomicFile, AWriterKilledAtAnyMomentLeavesTheOldFileOrTheNewWhole) {
  const auto dir = TempDir();
  const auto path = dir / "plan.json";
  const std::string a(8 << 20, 'a'), b(8 << 20, 'b');
  WriteFileAtomically(path, a);
  std::mt19937_64 random(21);
  int killed_mid_write = 0;
  for (int kill_number = 0; kill_number < 25; ++kill_number) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      for (int i = 0;; ++i) WriteFileAtomically(path, i % 2 == 0 ? b : a);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(1000 + random() % 60000));
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    const std::string now = ReadFile(path);
    EXPECT_TRUE(now == a || now == b)
        << "kill " << kill_number << ": " << now.size() << " bytes, neither content whole";
    if (std::filesystem::exists(path.string() + ".tmp-" + std::to_string(pid))) ++killed_mid_write;
  }
  EXPECT_GT(killed_mid_write, 5) << "the kills did not land in the middle of a write";
  // The next write removes what the killed writers left.
  WriteFileAtomically(path, "done");
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1) << "a killed writer's temporary was left behind";
}

// Every file Cairn writes goes through WriteFileAtomically: any other way to
// write a file in the sources is listed here with its reason, and a new one
// fails this test until it is moved to the atomic writer or listed.
TEST(AtomicFile, EveryFileCairnWritesGoesThroughTheAtomicWriter) {
  const std::map<std::string, std::string> allowed = {
      {"engine/core/atomic_file.cc", "the atomic writer itself"},
      {"engine/execution/journal.cc",
       "the execution journal: append-only, each line fsynced before the executor goes on, a line "
       "cut by a crash dropped with a warning on reading (docs/execution.md); created whole by "
       "link()"},
      {"engine/robot/ur/emulator.cc",
       "the emulator's --record traffic log: a stream of packets, not a document anyone reopens"},
      {"app/cli/child_process.cc",
       "a child process's standard output and error (bench resources' measured jobs, explore's "
       "workers): a log written as the child runs"},
  };
  const std::regex writes(
      R"((std::ofstream|std::fstream|\bfopen\(|O_WRONLY|O_RDWR|stbi_write_(png|jpg|bmp|tga|hdr)\(|std::filesystem::copy|fs::copy|\bcreat\())");
  std::set<std::string> found;
  for (const char* area : {"engine", "app", "ui", "web/server"}) {
    const auto root = std::filesystem::path(CAIRN_SOURCE_DIR) / area;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) {
      const std::string ext = entry.path().extension().string();
      if (ext != ".cc" && ext != ".h") continue;
      const std::string relative =
          std::filesystem::relative(entry.path(), CAIRN_SOURCE_DIR).generic_string();
      std::ifstream in(entry.path());
      std::string line;
      for (int number = 1; std::getline(in, line); ++number) {
        const std::string code = line.substr(0, line.find("//"));
        if (!std::regex_search(code, writes)) continue;
        found.insert(relative);
        EXPECT_TRUE(allowed.count(relative) > 0)
            << relative << ":" << number << " writes a file outside the atomic writer: " << line;
      }
    }
  }
  for (const auto& [file, reason] : allowed) {
    EXPECT_TRUE(found.count(file) > 0) << file << " is listed but writes no file any more";
  }
}

}  // namespace
}  // namespace cairn
