// The web console's API against a real server on a free 127.0.0.1 port: a
// real design session (engine/session) on the session loop, civetweb, and a
// real HTTP/WebSocket client. No mock between them.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "tests/studio/test_library.h"
#include "web/server/api.h"
#include "web/server/http_client.h"
#include "web/server/http_server.h"
#include "web/server/session_host.h"

namespace cairn::web {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kToken = "operator-token-for-the-tests-0123456789";
const std::string kJson = "Content-Type: application/json";
const std::string kBearer = std::string("Authorization: Bearer ") + kToken;

// One server over one session, as `cairn serve` wires them (no renderer: the
// picture routes say so with 501).
struct Console {
  explicit Console(const std::string& name) {
    folder = fs::path(CAIRN_BINARY_DIR) / "test-output" / "web" / name;
    fs::remove_all(folder);
    fs::create_directories(folder);
    SessionHostOptions session;
    session.state_folder = folder / "state";
    session.project = folder / "design.cairn";
    session.library = studio::testing::TestLibraryFolder();
    session.planner_threads = 2;
    host = std::make_unique<SessionHost>(session);
    ApiOptions options;
    options.token = kToken;
    api = std::make_unique<Api>(*host, options);
    server = std::make_unique<Server>(ServerOptions{}, api->MakeHandlers());
    host->SetPublisher([this](const std::string& message) { server->Broadcast(message); });
  }
  ~Console() {
    host->SetPublisher(nullptr);  // the server goes first
    server.reset();
  }
  HttpResult Get(const std::string& path) const { return Fetch(server->port(), "GET", path); }
  HttpResult Post(const std::string& path, const json& body = json::object(),
                  std::vector<std::string> headers = {kJson}) const {
    return Fetch(server->port(), "POST", path, body.dump(), headers);
  }
  HttpResult Patch(const std::string& path, const json& body) const {
    return Fetch(server->port(), "PATCH", path, body.dump(), {kJson});
  }
  json GetJson(const std::string& path) const {
    const HttpResult result = Get(path);
    EXPECT_EQ(result.status, 200) << path << ": " << result.body << result.error;
    return json::parse(result.body, nullptr, false);
  }
  // Polls the current job until none runs.
  void WaitForJob() const {
    for (int i = 0; i < 600; ++i) {
      if (!GetJson("/api/jobs/current").value("running", true)) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "the job did not finish in 60 s";
  }
  json State() const { return GetJson("/api/state"); }

  fs::path folder;
  std::unique_ptr<SessionHost> host;
  std::unique_ptr<Api> api;
  std::unique_ptr<Server> server;
};

// Polls GET /api/execution until it is `status` with the robot idle (60 s at most).
json WaitForExecution(const Console& console, const std::string& status) {
  json execution;
  for (int i = 0; i < 600; ++i) {
    execution = console.GetJson("/api/execution");
    if (execution["status"] == status && !execution["busy"].get<bool>()) return execution;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ADD_FAILURE() << "the execution did not become " << status << ": " << execution.dump();
  return execution;
}

// Plans `count` stones and accepts them; returns the state after.
json PlanAndAccept(const Console& console, int count) {
  const HttpResult job = console.Post("/api/jobs/plan-tower", {{"count", count}});
  EXPECT_EQ(job.status, 202) << job.body;
  console.WaitForJob();
  json state = console.State();
  const size_t placed = state["plan"]["plan"]["placements"].size();
  EXPECT_EQ(placed, static_cast<size_t>(count)) << state["log"].dump();
  for (size_t i = 0; i < placed; ++i) {
    EXPECT_EQ(
        console.Patch("/api/placements/" + std::to_string(i), {{"status", "accepted"}}).status,
        200);
  }
  return console.State();
}

TEST(WebApi, TheLibraryAndEachStoneAreServedWithTheirMeshes) {
  Console console("library");
  const json library = console.GetJson("/api/library");
  ASSERT_EQ(library["stones"].size(), 6u);
  const std::string id = library["stones"][0]["id"];
  EXPECT_GT(library["stones"][0]["mass"].get<double>(), 0.0);
  const json stone = console.GetJson("/api/stones/" + id);
  EXPECT_EQ(stone["id"], id);
  EXPECT_EQ(stone["mesh"], "/api/stones/" + id + "/mesh.glb");
  const HttpResult mesh = console.Get("/api/stones/" + id + "/mesh.glb");
  ASSERT_EQ(mesh.status, 200);
  EXPECT_EQ(mesh.headers.at("content-type"), "model/gltf-binary");
  EXPECT_EQ(mesh.body.substr(0, 4), "glTF");
  EXPECT_NE(mesh.body.find("\"name\":\"" + id + "\""), std::string::npos) << "the node is named";
  const HttpResult simulation = console.Get("/api/stones/" + id + "/simulation.glb");
  ASSERT_EQ(simulation.status, 200);
  EXPECT_LT(simulation.body.size(), mesh.body.size()) << "the simulation mesh is the decimated one";
  // Every answer carries the security headers.
  EXPECT_EQ(mesh.headers.at("x-content-type-options"), "nosniff");
  EXPECT_NE(mesh.headers.at("content-security-policy").find("frame-ancestors 'none'"),
            std::string::npos);
}

TEST(WebApi, PlanningIsABackgroundJobAndASecondOneIsRefusedWithTheRunningJobsId) {
  Console console("jobs");
  const HttpResult first = console.Post("/api/jobs/plan-tower", {{"count", 3}});
  ASSERT_EQ(first.status, 202) << first.body;
  const std::string id = json::parse(first.body)["job"];
  EXPECT_EQ(id.rfind("plan-tower-", 0), 0u);
  // The request thread came back at once; the state is still readable.
  EXPECT_EQ(console.Get("/api/state").status, 200);
  const HttpResult second = console.Post("/api/jobs/propose");
  EXPECT_EQ(second.status, 409);
  EXPECT_EQ(json::parse(second.body)["error"], "a job is running: " + id);
  console.WaitForJob();
  const json state = console.State();
  ASSERT_EQ(state["plan"]["plan"]["placements"].size(), 3u);
  for (const json& placement : state["plan"]["plan"]["placements"]) {
    EXPECT_EQ(placement["status"], "proposed");
    // The weighted terms add up to the total the planner computed.
    double sum = 0.0;
    for (const json& term : placement["weighted_terms"]) sum += term["weighted"].get<double>();
    EXPECT_NEAR(sum, placement["cost"]["total"].get<double>(), 1e-9);
  }
  // A cancel with nothing running is a 404.
  EXPECT_EQ(console.Post("/api/jobs/current/cancel").status, 404);
}

TEST(WebApi, EditsAreUndoableAndEveryChangeIsSavedToTheProjectFile) {
  Console console("edits");
  const json planned = PlanAndAccept(console, 2);
  const long long revision = planned["plan"]["revision"];
  EXPECT_EQ(planned["plan"]["plan"]["placements"][1]["status"], "accepted");
  EXPECT_EQ(planned["plan"]["undo"].get<std::string>().rfind("Accept", 0), 0u);
  // Saved atomically on every change: the file on disk holds the accepted stones.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const json saved = json::parse(ReadFile(console.folder / "design.cairn"));
  EXPECT_EQ(saved["plan"]["placements"][1]["status"], "accepted");

  const HttpResult undo = console.Post("/api/undo");
  ASSERT_EQ(undo.status, 200) << undo.body;
  EXPECT_EQ(json::parse(undo.body)["undo"], planned["plan"]["undo"]);
  json state = console.State();
  EXPECT_GT(state["plan"]["revision"].get<long long>(), revision);
  EXPECT_EQ(state["plan"]["plan"]["placements"][1]["status"], "proposed");
  ASSERT_EQ(console.Post("/api/redo").status, 200);
  EXPECT_EQ(console.State()["plan"]["plan"]["placements"][1]["status"], "accepted");

  // Move, lock and remove a placement.
  json pose = state["plan"]["plan"]["placements"][1]["pose"];
  pose["position"][0] = pose["position"][0].get<double>() + 0.01;
  ASSERT_EQ(console.Patch("/api/placements/1", {{"pose", pose}, {"status", "locked"}}).status, 200);
  state = console.State();
  EXPECT_EQ(state["plan"]["plan"]["placements"][1]["status"], "locked");
  EXPECT_NEAR(state["plan"]["plan"]["placements"][1]["pose"]["position"][0].get<double>(),
              pose["position"][0].get<double>(), 1e-9);
  ASSERT_EQ(Fetch(console.server->port(), "DELETE", "/api/placements/1").status, 200);
  EXPECT_EQ(console.State()["plan"]["plan"]["placements"].size(), 1u);
}

TEST(WebApi, TheDropTestGivesEveryJudgesVerdict) {
  Console console("drop");
  PlanAndAccept(console, 2);
  const HttpResult job = console.Post("/api/jobs/drop-test");
  ASSERT_EQ(job.status, 202) << job.body;
  console.WaitForJob();
  const json drop = console.State()["plan"]["drop_test"];
  ASSERT_TRUE(drop.is_object()) << console.State()["log"].dump();
  EXPECT_TRUE(drop["current"].get<bool>());
  EXPECT_TRUE(drop["bullet"]["evaluated"].get<bool>());
  EXPECT_TRUE(drop["mujoco"]["evaluated"].get<bool>());
  EXPECT_TRUE(drop["equilibrium"]["evaluated"].get<bool>());
  EXPECT_EQ(drop["bullet"]["stones"].size(), 2u);
}

TEST(WebApi, TheExportHasOneNamedNodePerStone) {
  Console console("export");
  const json state = PlanAndAccept(console, 2);
  const HttpResult obj = console.Get("/api/export.obj");
  ASSERT_EQ(obj.status, 200) << obj.body;
  EXPECT_EQ(obj.headers.at("content-disposition"), "attachment; filename=\"stack.obj\"");
  for (const json& placement : state["plan"]["plan"]["placements"]) {
    const std::string id = placement["stone_id"];
    EXPECT_NE(obj.body.find("\ng " + id + "\n"), std::string::npos) << id;
  }
  const HttpResult glb = console.Get("/api/export.glb");
  ASSERT_EQ(glb.status, 200);
  EXPECT_EQ(glb.body.substr(0, 4), "glTF");
}

TEST(WebApi, AnOperatorApprovesWithTheTokenAndTheJournalSaysWhoAndWhere) {
  Console console("execute");
  PlanAndAccept(console, 1);
  // Without the token: refused, and nothing starts.
  EXPECT_EQ(console.Post("/api/execution/start", {{"operator", "ada"}}).status, 401);
  EXPECT_FALSE(console.GetJson("/api/execution")["active"].get<bool>());
  const HttpResult start =
      console.Post("/api/execution/start", {{"operator", "ada"}}, {kJson, kBearer});
  ASSERT_EQ(start.status, 202) << start.body;
  json execution = WaitForExecution(console, "awaiting_approval");
  // Stop and resume: the robot stops at once; resuming measures afresh and asks again.
  ASSERT_EQ(console.Post("/api/execution/stop", {{"operator", "grace"}}, {kJson, kBearer}).status,
            202);
  WaitForExecution(console, "stopped");
  ASSERT_EQ(console.Post("/api/execution/resume", json::object(), {kJson, kBearer}).status, 202);
  execution = WaitForExecution(console, "awaiting_approval");
  ASSERT_EQ(execution["status"], "awaiting_approval");
  const json pending = execution["pending"];
  // An approval of something else than what was shown is refused as stale.
  const HttpResult stale = console.Post("/api/execution/approve",
                                        {{"operator", "grace"},
                                         {"step", pending["step"]},
                                         {"plan_revision", pending["plan_revision"]},
                                         {"state_hash", "0000000000000000"}},
                                        {kJson, kBearer});
  EXPECT_EQ(stale.status, 409);
  EXPECT_NE(json::parse(stale.body)["error"].get<std::string>().find("stale"), std::string::npos);
  const HttpResult approve = console.Post("/api/execution/approve",
                                          {{"operator", "grace"},
                                           {"step", pending["step"]},
                                           {"plan_revision", pending["plan_revision"]},
                                           {"state_hash", pending["state_hash"]}},
                                          {kJson, kBearer});
  ASSERT_EQ(approve.status, 202) << approve.body;
  execution = WaitForExecution(console, "finished");
  EXPECT_EQ(execution["placed"], 1);
  const json journal = console.GetJson("/api/execution/journal");
  bool approved_in_web = false;
  for (const json& entry : journal["entries"]) {
    if (entry.value("state", "") == "approved") {
      EXPECT_EQ(entry["operator"], "grace");
      EXPECT_EQ(entry["face"], "web");
      approved_in_web = true;
    }
  }
  EXPECT_TRUE(approved_in_web) << journal.dump();
}

TEST(WebApi, ViewersGetTheFullStateFirstAndStayInSync) {
  Console console("sync");
  WebSocketViewer early(console.server->port());
  ASSERT_TRUE(early.connected()) << early.error();
  ASSERT_TRUE(early.WaitForMessages(1, 5000));
  EXPECT_EQ(json::parse(early.messages()[0])["type"], "state");
  PlanAndAccept(console, 1);
  // A late joiner's first message is the whole state, as it is now.
  WebSocketViewer late(console.server->port());
  ASSERT_TRUE(late.WaitForMessages(1, 5000));
  const json late_state = json::parse(late.messages()[0]);
  ASSERT_EQ(late_state["type"], "state");
  const long long revision = late_state["plan"]["revision"];
  EXPECT_EQ(late_state["plan"]["plan"]["placements"].size(), 1u);
  // The early viewer saw the same revision go by as a "plan" message.
  bool seen = false;
  for (int i = 0; i < 50 && !seen; ++i) {
    for (const std::string& text : early.messages()) {
      const json message = json::parse(text);
      seen = seen || (message["type"] == "plan" && message["plan"]["revision"] == revision);
    }
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(seen);
  // An undo reaches both.
  const size_t early_count = early.messages().size(), late_count = late.messages().size();
  ASSERT_EQ(console.Post("/api/undo").status, 200);
  ASSERT_TRUE(early.WaitForMessages(early_count + 1, 5000));
  ASSERT_TRUE(late.WaitForMessages(late_count + 1, 5000));
  EXPECT_EQ(console.server->viewers(), 2);
  // While the live preview plays, every sync sends the stones' poses.
  const size_t before = early.messages().size();
  ASSERT_EQ(console.Post("/api/simulation", {{"action", "play"}}).status, 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  ASSERT_EQ(console.Post("/api/simulation", {{"action", "pause"}}).status, 200);
  int frames = 0;
  const std::vector<std::string> messages = early.messages();
  for (size_t i = before; i < messages.size(); ++i) {
    const json message = json::parse(messages[i]);
    if (message["type"] != "frame") continue;
    ++frames;
    EXPECT_EQ(message["poses"].size(), 1u);
  }
  EXPECT_GE(frames, 10) << "about 30 frames a second while playing";
}

TEST(WebApi, AWebSocketFromAnotherOriginIsRefusedAndAnOversizeMessageClosesIt) {
  Console console("origin");
  WebSocketViewer foreign(console.server->port(), "http://evil.example");
  EXPECT_FALSE(foreign.connected());
  const std::string own = "http://127.0.0.1:" + std::to_string(console.server->port());
  WebSocketViewer viewer(console.server->port(), own);
  ASSERT_TRUE(viewer.connected()) << viewer.error();
  ASSERT_TRUE(viewer.WaitForMessages(1, 5000));
  EXPECT_TRUE(viewer.Send("hello"));
  EXPECT_TRUE(viewer.Send(std::string(64 * 1024, 'x')));
  EXPECT_TRUE(viewer.WaitForClose(5000)) << "a 64 KiB message must close the connection";
  EXPECT_EQ(console.Get("/healthz").status, 200);
}

// ---- malformed requests: each gets its documented 4xx and a JSON error ----

struct BadRequest {
  std::string method;
  std::string path;
  std::string body;
  std::vector<std::string> headers;
  int status;
  std::string error;  ///< a part of the error message
};

TEST(WebApi, FortyMalformedRequestsGetTheirFourHundredsAndChangeNothing) {
  Console console("malformed");
  PlanAndAccept(console, 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::string project_before = ReadFile(console.folder / "design.cairn");
  const std::string huge(2 << 20, ' ');
  const std::vector<BadRequest> cases = {
      {"GET", "/api/nothing", "", {}, 404, "no such route"},
      {"GET", "/api", "", {}, 404, "no such route"},
      {"GET", "/api/stones/nope", "", {}, 404, "no stone 'nope'"},
      {"GET", "/api/stones/nope/mesh.glb", "", {}, 404, "no stone 'nope'"},
      // A byte that is not UTF-8 in the named stone: the answer names it as
      // U+FFFD (before, dumping the error threw and ended the server).
      {"GET",
       "/api/stones/a%85b",
       "",
       {},
       404,
       "no stone 'a\xEF\xBF\xBD"
       "b'"},
      {"GET", "/api/stones/nope/thumbnail.png", "", {}, 501, "no renderer"},
      {"GET", "/api/render.png", "", {}, 501, "no renderer"},
      {"GET", "/api/export.fbx", "", {}, 404, "no such route"},
      {"PATCH",
       "/api/placements/99",
       R"({"status":"accepted"})",
       {kJson},
       404,
       "no placement '99'"},
      {"PATCH", "/api/placements/abc", R"({"status":"accepted"})", {kJson}, 404, "no placement"},
      {"PATCH", "/api/placements/-1", R"({"status":"accepted"})", {kJson}, 404, "no placement"},
      {"PATCH", "/api/placements/0", R"({"status":"sideways"})", {kJson}, 400, "field 'status'"},
      {"PATCH", "/api/placements/0", R"({})", {kJson}, 400, "nothing to change"},
      {"PATCH", "/api/placements/0", R"({"pose":{"position":[1,2]}})", {kJson}, 400, "pose"},
      {"PATCH", "/api/placements/0", R"({"pose":"up"})", {kJson}, 400, "pose"},
      {"DELETE", "/api/placements/5", "", {}, 404, "no placement '5'"},
      {"POST", "/api/jobs/plan-tower", "{", {kJson}, 400, "not valid JSON"},
      {"POST", "/api/jobs/plan-tower", "[1]", {kJson}, 400, "must be a JSON object"},
      {"POST", "/api/jobs/plan-tower", R"({"count":"3"})", {kJson}, 400, "field 'count'"},
      {"POST", "/api/jobs/plan-tower", R"({"count":0})", {kJson}, 400, "field 'count'"},
      {"POST", "/api/jobs/plan-tower", R"({"count":51})", {kJson}, 400, "field 'count'"},
      {"POST", "/api/jobs/plan-tower", R"({"count":2.5})", {kJson}, 400, "field 'count'"},
      {"POST", "/api/jobs/plan-tower", R"({"cnt":3})", {kJson}, 400, "unknown field 'cnt'"},
      {"POST",
       "/api/jobs/plan-tower",
       R"({"count":3})",
       {"Content-Type: text/plain"},
       415,
       "application/json"},
      {"POST", "/api/jobs/plan-tower", huge, {kJson}, 413, "over the limit"},
      {"POST",
       "/api/jobs/plan-tower",
       "",
       {kJson, "Content-Length: 999999999"},
       413,
       "over the limit"},
      {"GET", "/api/jobs/propose", "", {}, 405, "use POST"},
      {"PUT", "/api/state", "{}", {kJson}, 405, "use GET"},
      {"DELETE", "/api/undo", "", {}, 405, "use POST"},
      {"POST", "/api/redo", "", {}, 409, "nothing to redo"},
      {"POST", "/api/jobs/current/cancel", "", {}, 404, "no job is running"},
      {"POST", "/api/simulation", R"({"action":"fly"})", {kJson}, 400, "field 'action'"},
      {"POST", "/api/simulation", R"({"action":3})", {kJson}, 400, "field 'action'"},
      {"POST", "/api/simulation", R"({})", {kJson}, 400, "field 'action' is required"},
      {"POST", "/api/simulation", R"({"action":"play","speed":-1})", {kJson}, 400, "field 'speed'"},
      {"POST",
       "/api/simulation",
       R"({"action":"play","speed":"fast"})",
       {kJson},
       400,
       "field 'speed'"},
      {"POST", "/api/placements", R"({})", {kJson}, 400, "field 'stone_id' is required"},
      {"POST", "/api/placements", R"({"stone_id":"nope"})", {kJson}, 404, "no stone 'nope'"},
      {"POST", "/api/placements", R"({"stone_id":7})", {kJson}, 400, "field 'stone_id'"},
      {"POST", "/api/execution/start", R"({"operator":"ada"})", {kJson}, 401, "operator token"},
      {"POST",
       "/api/execution/start",
       R"({"operator":"ada"})",
       {kJson, "Authorization: Bearer wrong"},
       403,
       "not the operator's"},
      {"POST",
       "/api/execution/start",
       R"({"operator":"ada"})",
       {kJson, "Authorization: Basic YWRhOmFkYQ=="},
       403,
       "not the operator's"},
      {"POST", "/api/execution/start", R"({})", {kJson, kBearer}, 400, "field 'operator'"},
      {"POST",
       "/api/execution/approve",
       R"({"operator":"ada"})",
       {kJson, kBearer},
       400,
       "field 'step'"},
      {"POST",
       "/api/execution/approve",
       R"({"operator":"ada","step":0})",
       {kJson, kBearer},
       400,
       "plan_revision"},
      {"POST",
       "/api/execution/approve",
       R"({"operator":"ada","step":0,"plan_revision":"a","state_hash":"b"})",
       {kJson, kBearer},
       409,
       "no placement is awaiting approval"},
      {"POST",
       "/api/execution/reject",
       R"({"operator":"ada","step":0,"choice":"maybe"})",
       {kJson, kBearer},
       400,
       "field 'choice'"},
      {"POST", "/api/execution/resume", "", {kBearer}, 409, "no execution to resume"},
      {"POST", "/api/execution/stop", "", {kBearer}, 409, "no execution to stop"},
      {"GET", "/api/execution/journal", "", {}, 404, "no execution has a journal"},
      {"GET", "/../../etc/passwd", "", {}, 404, ""},
      {"GET", "/%2e%2e/%2e%2e/etc/passwd", "", {}, 404, ""},
      {"GET", "/index.html", "", {}, 404, "client is not built"},
      {"POST", "/index.html", "", {}, 405, "use GET"},
  };
  ASSERT_GE(cases.size(), 40u);
  for (const BadRequest& bad : cases) {
    const HttpResult result =
        Fetch(console.server->port(), bad.method, bad.path, bad.body, bad.headers);
    const std::string where = bad.method + " " + bad.path + " " + bad.body.substr(0, 60);
    EXPECT_EQ(result.status, bad.status) << where << ": " << result.body << result.error;
    const json body = json::parse(result.body, nullptr, false);
    ASSERT_TRUE(body.is_object()) << where << ": not JSON: " << result.body.substr(0, 200);
    EXPECT_EQ(body.value("status", 0), bad.status) << where;
    EXPECT_NE(body.value("error", "").find(bad.error), std::string::npos)
        << where << ": " << body.value("error", "");
    if (bad.status == 405) {
      EXPECT_EQ(result.headers.count("allow"), 1u) << where;
    }
    if (bad.status == 401) {
      EXPECT_EQ(result.headers.count("www-authenticate"), 1u) << where;
    }
  }
  // The server is still up and the design untouched.
  EXPECT_EQ(console.Get("/healthz").status, 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(ReadFile(console.folder / "design.cairn"), project_before);
}

TEST(WebApi, TheOperatorTokenFileIsMadeForTheUserAloneAndRefusedWhenOthersCanReadIt) {
  const fs::path folder = fs::path(CAIRN_BINARY_DIR) / "test-output" / "web" / "token";
  fs::remove_all(folder);
  bool created = false;
  const std::string token = LoadOrCreateToken(folder / "token", &created);
  EXPECT_TRUE(created);
  EXPECT_EQ(token.size(), 64u);
  EXPECT_EQ(fs::status(folder / "token").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(LoadOrCreateToken(folder / "token", &created), token);
  EXPECT_FALSE(created);
  EXPECT_NE(GenerateToken(), token);
  fs::permissions(folder / "token", fs::perms::group_read, fs::perm_options::add);
  try {
    LoadOrCreateToken(folder / "token", &created);
    FAIL() << "a token readable by the group was accepted";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (folder / "token").string() +
                  ": the operator token file is readable by others (chmod 600 it)");
  }
}

}  // namespace
}  // namespace cairn::web
