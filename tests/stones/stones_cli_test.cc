// `cairn stones …` and `cairn bench stones` as a user runs them: exit codes
// and the one-line error messages.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "engine/geometry/mesh_io.h"
#include "tests/stones/test_support.h"

namespace cairn::stones {
namespace {

using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

RunResult RunCairn(const std::string& arguments, const TempDir& scratch) {
  const std::string out = (scratch / "stdout.txt").string(),
                    err = (scratch / "stderr.txt").string();
  const std::string command =
      std::string(CAIRN_BINARY_DIR) + "/bin/cairn " + arguments + " >" + out + " 2>" + err;
  const int status = std::system(command.c_str());
  RunResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadText(out);
  result.err = ReadText(err);
  return result;
}

TEST(StoneCli, BadMeshFilesFailWithOneLine) {
  TempDir dir("cli-bad");
  TempDir scratch("cli-scratch");
  std::string garbage(2048, '\0');
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>((i * 7919 + 13) % 256);
  WriteText(dir / "garbage.obj", garbage);
  WriteText(dir / "empty.obj", "");
  WriteText(dir / "truncated.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4");
  WriteText(dir / "nan.obj",
            "v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  WriteText(dir / "nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  const std::pair<const char*, std::string> cases[] = {
      {"garbage.obj", "not a text OBJ file (binary data)"},
      {"empty.obj", "empty file"},
      {"truncated.obj", "truncated (the last line 'f 1 4' is incomplete)"},
      {"nan.obj", "line 3: non-finite vertex coordinate 'nan'"},
      {"nofaces.obj", "no triangle faces"},
  };
  for (const auto& [file, problem] : cases) {
    const RunResult result = RunCairn("stones import " + (dir / file).string(), scratch);
    EXPECT_EQ(result.exit_code, 1) << file;
    EXPECT_EQ(result.err, "cairn: " + (dir / file).string() + ": " + problem + "\n") << file;
    EXPECT_EQ(result.out, "") << file;
  }
  const RunResult missing = RunCairn("stones info " + (dir / "nolib").string(), scratch);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(missing.err, "cairn: " + (dir / "nolib").string() + ": not a stone library folder\n");
}

TEST(StoneCli, ImportInfoExportGenerate) {
  TempDir scans("cli-scans");
  TempDir work("cli-work");
  TempDir scratch("cli-scratch2");
  geometry::ExportMesh(geometry::MakeBox({20, 10, 5}), scans / "block.obj");
  geometry::ExportMesh(geometry::MakeEllipsoid({9, 6, 4}, 12, 24), scans / "egg.ply");
  WriteText(scans / "bad.obj", "");

  // Some stones refused: the library is written, exit code 2 says so.
  RunResult result = RunCairn(
      "stones import " + scans.path().string() + " -o " + (work / "lib").string(), scratch);
  EXPECT_EQ(result.exit_code, 2) << result.err;
  EXPECT_EQ(result.err, "cairn: 1 of 3 stones refused (listed above)\n");
  EXPECT_NE(result.out.find("bad  refused  " + (scans / "bad.obj").string() + ": empty file"),
            std::string::npos)
      << result.out;
  EXPECT_NE(result.out.find("3 stones: 2 ok, 0 repaired, 1 refused"), std::string::npos)
      << result.out;

  result = RunCairn("stones info --json " + (work / "lib").string(), scratch);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto info = nlohmann::json::parse(result.out);
  ASSERT_EQ(info.size(), 3u);
  EXPECT_EQ(info[0]["id"], "bad");
  EXPECT_EQ(info[0]["status"], "refused");
  EXPECT_TRUE(info[0]["mass_kg"].is_null());
  EXPECT_EQ(info[1]["id"], "block");
  EXPECT_EQ(info[1]["status"], "ok");
  EXPECT_NEAR(info[1]["volume_m3"].get<double>(), 0.001, 1e-12);
  EXPECT_NEAR(info[1]["mass_kg"].get<double>(), 2.6, 1e-9);
  EXPECT_EQ(info[1]["com_m"].size(), 3u);
  EXPECT_NEAR(info[1]["extents_m"][0].get<double>(), 0.2, 1e-9);
  EXPECT_EQ(info[1]["faces"], 12);
  EXPECT_TRUE(info[1]["warnings"].is_array());
  result = RunCairn("stones info " + (work / "lib").string(), scratch);
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("block "), std::string::npos);

  result = RunCairn(
      "stones export " + (work / "lib").string() + " --format stl -o " + (work / "out").string(),
      scratch);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_TRUE(std::filesystem::exists(work / "out/block.stl"));
  EXPECT_TRUE(std::filesystem::exists(work / "out/egg.stl"));
  EXPECT_FALSE(std::filesystem::exists(work / "out/bad.stl"));
  result = RunCairn(
      "stones export " + (work / "lib").string() + " --id nope -o " + (work / "out").string(),
      scratch);
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_EQ(result.err,
            "cairn: unknown stone id 'nope' in library " + (work / "lib").string() + "\n");

  result = RunCairn(
      "stones generate --count 2 --seed 9 --style river -o " + (work / "gen").string(), scratch);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  result = RunCairn("stones info --json " + (work / "gen").string(), scratch);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto generated = nlohmann::json::parse(result.out);
  ASSERT_EQ(generated.size(), 2u);
  EXPECT_EQ(generated[0]["id"], "river_000");
  result =
      RunCairn("stones generate --count 2 --style granite -o " + (work / "gen2").string(), scratch);
  EXPECT_NE(result.exit_code, 0);
}

TEST(StoneCli, BenchReportsMedians) {
  TempDir scans("cli-bench");
  TempDir scratch("cli-scratch3");
  for (int i = 0; i < 3; ++i) {
    geometry::ExportMesh(geometry::MakeEllipsoid({9.0 + i, 6, 4}, 24, 48),
                         scans / ("s" + std::to_string(i) + ".obj"));
  }
  const RunResult result =
      RunCairn("bench stones --repeat 1 --dir " + scans.path().string(), scratch);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("whole pipeline"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("median_ms"), std::string::npos);
}

}  // namespace
}  // namespace cairn::stones
