#include "web/server/api.h"

#include <sys/stat.h>

#include <fstream>
#include <random>
#include <sstream>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/core/text.h"
#include "engine/core/version.h"
#include "engine/execution/executor.h"
#include "engine/execution/journal.h"
#include "engine/geometry/scene_export.h"
#include "engine/project/project.h"

namespace cairn::web {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// A refusal with its HTTP status, thrown by the request checks below and
/// answered as a JSON error by Dispatch.
struct HttpError {
  int status;
  std::string message;
  std::map<std::string, std::string> headers;
};

Response JsonResponse(const json& body, int status = 200) {
  Response response;
  response.status = status;
  response.body = DumpJson(body);
  return response;
}

Response Bytes(std::string body, const std::string& content_type) {
  Response response;
  response.content_type = content_type;
  response.body = std::move(body);
  return response;
}

std::vector<std::string> Segments(const std::string& path) {
  std::vector<std::string> out;
  std::stringstream in(path);
  std::string part;
  while (std::getline(in, part, '/')) {
    if (!part.empty()) out.push_back(part);
  }
  return out;
}

// ---- the request's body: JSON, checked against the route's fields ----

/// The body as a JSON object (an empty body is {}).
/// Refuses: a body with a content type other than application/json (415),
/// malformed JSON or a non-object (400), a field not in `allowed` (400).
json Body(const Request& request, std::initializer_list<const char*> allowed) {
  if (request.body.empty()) return json::object();
  const std::string type = request.Header("content-type");
  if (type.rfind("application/json", 0) != 0) {
    throw HttpError{415, "request body must be application/json, not '" + type + "'", {}};
  }
  json body = json::parse(request.body, nullptr, false);
  if (body.is_discarded()) throw HttpError{400, "request body is not valid JSON", {}};
  if (!body.is_object()) throw HttpError{400, "request body must be a JSON object", {}};
  for (auto it = body.begin(); it != body.end(); ++it) {
    bool known = false;
    for (const char* name : allowed) known = known || it.key() == name;
    if (!known) throw HttpError{400, "unknown field '" + it.key() + "'", {}};
  }
  return body;
}

std::optional<long long> IntegerField(const json& body, const char* name, long long low,
                                      long long high) {
  if (!body.contains(name)) return std::nullopt;
  const json& value = body.at(name);
  if (!value.is_number_integer() || value.get<long long>() < low || value.get<long long>() > high) {
    throw HttpError{400,
                    std::string("field '") + name + "' must be an integer in " +
                        std::to_string(low) + ".." + std::to_string(high),
                    {}};
  }
  return value.get<long long>();
}

std::optional<std::string> StringField(const json& body, const char* name,
                                       size_t max_length = 200) {
  if (!body.contains(name)) return std::nullopt;
  const json& value = body.at(name);
  if (!value.is_string() || value.get<std::string>().size() > max_length) {
    throw HttpError{400,
                    std::string("field '") + name + "' must be a string of at most " +
                        std::to_string(max_length) + " characters",
                    {}};
  }
  return value.get<std::string>();
}

std::string RequiredString(const json& body, const char* name) {
  std::optional<std::string> value = StringField(body, name);
  if (!value || value->empty()) {
    throw HttpError{400, std::string("field '") + name + "' is required (a non-empty string)", {}};
  }
  return *value;
}

std::optional<Eigen::Isometry3d> PoseField(const json& body, const char* name) {
  if (!body.contains(name)) return std::nullopt;
  try {
    return planning::PoseFromJson(body.at(name), std::string("field '") + name + "'");
  } catch (const InputError& error) {
    throw HttpError{400, error.what(), {}};
  }
}

int QueryInteger(const Request& request, const char* name, int fallback, int low, int high) {
  const auto it = request.query.find(name);
  if (it == request.query.end()) return fallback;
  const std::optional<long long> value = ParseInteger(it->second);
  if (value && *value >= low && *value <= high) return static_cast<int>(*value);
  throw HttpError{400,
                  std::string("query '") + name + "' must be an integer in " + std::to_string(low) +
                      ".." + std::to_string(high),
                  {}};
}

// ---- the operator token ----

bool SameToken(const std::string& a, const std::string& b) {
  // Constant time in the token's length: no timing oracle.
  if (a.size() != b.size()) return false;
  unsigned char difference = 0;
  for (size_t i = 0; i < a.size(); ++i) difference |= static_cast<unsigned char>(a[i] ^ b[i]);
  return difference == 0;
}

void RequireOperator(const Request& request, const std::string& token) {
  const std::string header = request.Header("authorization");
  if (header.empty()) {
    throw HttpError{401,
                    "operator route: send the operator token as 'Authorization: Bearer <token>'",
                    {{"WWW-Authenticate", "Bearer realm=\"cairn operator\""}}};
  }
  const std::string prefix = "Bearer ";
  if (header.rfind(prefix, 0) != 0 || !SameToken(header.substr(prefix.size()), token)) {
    throw HttpError{403, "operator route: the token is not the operator's", {}};
  }
}

// ---- the session's answers ----

std::string LastError(const session::Session& session) {
  for (auto it = session.log().rbegin(); it != session.log().rend(); ++it) {
    if (it->level == session::LogEntry::Level::kError) return it->text;
  }
  return "refused";
}

int PlacementIndex(const session::Session& session, const std::string& text) {
  const std::optional<long long> index = ParseInteger(text);
  if (!index || *index < 0 || *index >= static_cast<long long>(session.placements().size())) {
    throw HttpError{404,
                    "no placement '" + text + "' (the design has " +
                        std::to_string(session.placements().size()) + ")",
                    {}};
  }
  return static_cast<int>(*index);
}

const stones::Stone& StoneOrThrow(const session::Session& session, const std::string& id) {
  const stones::Stone* stone = session.FindStone(id);
  if (stone == nullptr) throw HttpError{404, "no stone '" + id + "' in the library", {}};
  return *stone;
}

const char* ContentTypeOf(const fs::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json; charset=utf-8";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".woff2") return "font/woff2";
  return "application/octet-stream";
}

// The routes, for 405's Allow header: path pattern ("*" one segment) → methods.
const std::vector<std::pair<std::vector<std::string>, std::string>>& RouteTable() {
  static const std::vector<std::pair<std::vector<std::string>, std::string>> table = {
      {{"api", "state"}, "GET"},
      {{"api", "library"}, "GET"},
      {{"api", "stones", "*"}, "GET"},
      {{"api", "stones", "*", "mesh.glb"}, "GET"},
      {{"api", "stones", "*", "simulation.glb"}, "GET"},
      {{"api", "stones", "*", "thumbnail.png"}, "GET"},
      {{"api", "project"}, "GET"},
      {{"api", "plan"}, "GET"},
      {{"api", "jobs", "propose"}, "POST"},
      {{"api", "jobs", "plan-tower"}, "POST"},
      {{"api", "jobs", "drop-test"}, "POST"},
      {{"api", "jobs", "current"}, "GET"},
      {{"api", "jobs", "current", "cancel"}, "POST"},
      {{"api", "placements"}, "POST"},
      {{"api", "placements", "*"}, "PATCH, DELETE"},
      {{"api", "undo"}, "POST"},
      {{"api", "redo"}, "POST"},
      {{"api", "simulation"}, "POST"},
      {{"api", "render.png"}, "GET"},
      {{"api", "export.glb"}, "GET"},
      {{"api", "export.gltf"}, "GET"},
      {{"api", "export.obj"}, "GET"},
      {{"api", "execution"}, "GET"},
      {{"api", "execution", "journal"}, "GET"},
      {{"api", "execution", "start"}, "POST"},
      {{"api", "execution", "approve"}, "POST"},
      {{"api", "execution", "reject"}, "POST"},
      {{"api", "execution", "stop"}, "POST"},
      {{"api", "execution", "resume"}, "POST"},
  };
  return table;
}

// The methods `segments` allows, "" when no route has that shape.
std::string AllowedMethods(const std::vector<std::string>& segments) {
  for (const auto& [pattern, methods] : RouteTable()) {
    if (pattern.size() != segments.size()) continue;
    bool match = true;
    for (size_t i = 0; i < pattern.size(); ++i) {
      match = match && (pattern[i] == "*" || pattern[i] == segments[i]);
    }
    if (match) return methods;
  }
  return "";
}

}  // namespace

// ---------------------------------------------------------------- tokens

std::string GenerateToken() {
  std::random_device entropy;  // /dev/urandom on Linux
  static const char* hex = "0123456789abcdef";
  std::string token;
  for (int i = 0; i < 32; ++i) {
    const unsigned byte = entropy() & 0xffu;
    token += hex[byte >> 4];
    token += hex[byte & 0xf];
  }
  return token;
}

std::string LoadOrCreateToken(const fs::path& file, bool* created) {
  *created = false;
  if (!fs::exists(file)) {
    std::error_code error;
    if (file.has_parent_path()) fs::create_directories(file.parent_path(), error);
    const std::string token = GenerateToken();
    const mode_t before = umask(077);  // the file is born readable by the user only
    try {
      WriteFileAtomically(file, token + "\n");
    } catch (...) {
      umask(before);
      throw;
    }
    umask(before);
    fs::permissions(file, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace,
                    error);
    *created = true;
    return token;
  }
  const fs::perms perms = fs::status(file).permissions();
  if ((perms & (fs::perms::group_all | fs::perms::others_all)) != fs::perms::none) {
    throw InputError(file.string() +
                     ": the operator token file is readable by others (chmod 600 it)");
  }
  std::string token = ReadFile(file);
  token = token.substr(0, token.find_first_of("\r\n"));
  while (!token.empty() && (token.back() == ' ' || token.back() == '\t')) token.pop_back();
  if (token.size() < 16) {
    throw InputError(file.string() + ": the operator token is empty or shorter than 16 characters");
  }
  return token;
}

// ---------------------------------------------------------------- Api

Api::Api(SessionHost& host, ApiOptions options) : host_(host), options_(std::move(options)) {
  if (options_.token.empty()) throw InputError("web API: the operator token must not be empty");
}

Handlers Api::MakeHandlers() {
  Handlers handlers;
  handlers.dispatch = [this](const Request& request) { return Dispatch(request); };
  handlers.accept_websocket = [this](const std::string& origin, const std::string& host) {
    return AcceptWebSocket(origin, host);
  };
  handlers.websocket_greeting = [this] { return Greeting(); };
  return handlers;
}

bool Api::AcceptWebSocket(const std::string& origin, const std::string& host) const {
  if (origin.empty()) return true;  // not a browser: no page to ride on
  // A browser page may only connect from this server's own origin: a page
  // from elsewhere must not watch the cell (Cross-Site WebSocket Hijacking).
  const std::string scheme = "http://";
  if (origin.rfind(scheme, 0) != 0) return false;
  const std::string authority = origin.substr(scheme.size());
  if (authority == host) return true;
  // A Host without its port (some non-browser clients send that): the
  // origin's host name must still be this one.
  return host.find(':') == std::string::npos && authority.rfind(host + ":", 0) == 0 &&
         authority.find('/') == std::string::npos;
}

std::vector<std::string> Api::Greeting() const {
  const std::shared_ptr<const std::string> state = host_.StateText();
  return {state ? *state : std::string("{\"type\":\"state\"}")};
}

Response Api::Dispatch(const Request& request) {
  try {
    return Route(request);
  } catch (const HttpError& error) {
    Response response = JsonError(error.status, error.message);
    for (const auto& [name, value] : error.headers) response.headers[name] = value;
    return response;
  } catch (const json::exception& error) {
    return JsonError(400, std::string("request: ") + error.what());
  } catch (const InputError& error) {
    return JsonError(400, error.what());
  }
}

Response Api::Route(const Request& request) {
  const std::vector<std::string> s = Segments(request.path);
  const std::string& method = request.method;
  if (s.empty() || s[0] != "api") return Static(request);
  const std::string allowed = AllowedMethods(s);
  if (allowed.empty()) throw HttpError{404, "no such route: " + request.path, {}};
  if (allowed.find(method) == std::string::npos) {
    throw HttpError{405,
                    "method " + method + " not allowed on " + request.path + ": use " + allowed,
                    {{"Allow", allowed}}};
  }
  const std::string route = s.size() > 1 ? s[1] : "";
  if (route == "jobs") return Jobs(request, s);
  if (route == "placements" || route == "undo" || route == "redo" || route == "simulation") {
    return Edit(request, s);
  }
  if (route == "execution") return Execution(request, s);
  return Read(request, s);
}

// Reading: the state, the library and stones, the documents, pictures, exports.
Response Api::Read(const Request& request, const std::vector<std::string>& s) {
  const std::string route = s.size() > 1 ? s[1] : "";
  if (route == "state") return Bytes(*host_.StateText(), "application/json; charset=utf-8");
  if (route == "library") {
    return JsonResponse(host_.Call([](session::Session& session) { return LibraryJson(session); }));
  }
  if (route == "stones") {
    const std::string& id = s[2];
    if (s.size() == 3) {
      return JsonResponse(host_.Call(
          [&](session::Session& session) { return StoneJson(StoneOrThrow(session, id)); }));
    }
    if (s[3] == "thumbnail.png") return Thumbnail(id);
    const bool simulation = s[3] == "simulation.glb";
    return Bytes(host_.Call([&](session::Session& session) {
      const stones::Stone& stone = StoneOrThrow(session, id);
      return geometry::FormatScene({{id, simulation ? &stone.simulation_mesh : &stone.mesh}},
                                   ".glb");
    }),
                 "model/gltf-binary");
  }
  if (route == "project") {
    return JsonResponse(host_.Call(
        [](session::Session& session) { return project::ProjectToJson(session.project()); }));
  }
  if (route == "plan") {
    return JsonResponse(host_.Call(
        [](session::Session& session) { return planning::PlanToJson(session.project().plan); }));
  }
  if (route == "render.png") return RenderView(request);
  if (route.rfind("export.", 0) == 0) {
    const std::string extension = route.substr(route.find('.'));
    Response response = Bytes(host_.Call([&](session::Session& session) {
      const auto parts = session.StackScene();
      if (parts.empty()) {
        throw HttpError{409, "the design has no stones to export", {}};
      }
      return geometry::FormatScene(parts, extension);
    }),
                              extension == ".glb"    ? "model/gltf-binary"
                              : extension == ".gltf" ? "model/gltf+json"
                                                     : "model/obj");
    response.headers["Content-Disposition"] = "attachment; filename=\"stack" + extension + "\"";
    return response;
  }

  throw HttpError{404, "no such route: " + request.path, {}};
}

// Background jobs, one at a time.
Response Api::Jobs(const Request& request, const std::vector<std::string>& s) {
  const std::string route = s.size() > 1 ? s[1] : "";
  if (route == "jobs") {
    if (s[2] == "current") {
      if (s.size() == 3) {
        return JsonResponse(host_.Call([this](session::Session& session) {
          return JobStateJson(session, host_.RunningJob());
        }));
      }
      return JsonResponse(host_.Call([this](session::Session& session) {
        if (!session.job().running()) throw HttpError{404, "no job is running", {}};
        const std::string id = host_.RunningJob();
        session.CancelJob();
        return json{{"cancelled", id}};
      }));
    }
    const json body = Body(request, {"count"});
    const std::optional<long long> count = IntegerField(body, "count", 1, 50);
    const std::string kind = s[2];
    return JsonResponse(host_.Call([&](session::Session& session) {
      if (session.job().running()) {
        throw HttpError{409, "a job is running: " + host_.RunningJob(), {}};
      }
      if (kind == "propose") session.ProposeNext();
      if (kind == "plan-tower") {
        if (count) session.SetTowerCount(static_cast<int>(*count));
        session.PlanTower();
      }
      if (kind == "drop-test") session.DropTest();
      if (!session.job().running()) throw HttpError{422, LastError(session), {}};
      return json{{"job", host_.BeginJob(kind)}, {"label", session.job().label()}};
    }),
                        202);
  }

  throw HttpError{404, "no such route: " + request.path, {}};
}

// Edits, each one undo step, and the live preview.
Response Api::Edit(const Request& request, const std::vector<std::string>& s) {
  const std::string& method = request.method;
  const std::string route = s.size() > 1 ? s[1] : "";
  if (route == "placements" && s.size() == 2) {
    const json body = Body(request, {"stone_id", "pose"});
    const std::string stone_id = RequiredString(body, "stone_id");
    const std::optional<Eigen::Isometry3d> pose = PoseField(body, "pose");
    return JsonResponse(host_.Call([&](session::Session& session) {
      StoneOrThrow(session, stone_id);
      session.Place(stone_id, pose.value_or(Eigen::Isometry3d::Identity()));
      return json{{"revision", session.revision()}, {"index", session.placements().size() - 1}};
    }),
                        201);
  }
  if (route == "placements") {
    if (method == "DELETE") {
      return JsonResponse(host_.Call([&](session::Session& session) {
        session.Remove(PlacementIndex(session, s[2]));
        return json{{"revision", session.revision()}};
      }));
    }
    const json body = Body(request, {"pose", "status"});
    const std::optional<Eigen::Isometry3d> pose = PoseField(body, "pose");
    const std::optional<std::string> status = StringField(body, "status");
    if (status && *status != "accepted" && *status != "locked" && *status != "unlocked") {
      throw HttpError{400, "field 'status' must be 'accepted', 'locked' or 'unlocked'", {}};
    }
    if (!pose && !status) throw HttpError{400, "nothing to change: give 'pose' or 'status'", {}};
    return JsonResponse(host_.Call([&](session::Session& session) {
      const int index = PlacementIndex(session, s[2]);
      if (pose) session.SetPose(index, *pose);
      if (status == "accepted") session.Accept(index);
      if (status == "locked") session.SetLocked(index, true);
      if (status == "unlocked") session.SetLocked(index, false);
      return json{{"revision", session.revision()}};
    }));
  }
  if (route == "undo" || route == "redo") {
    Body(request, {});
    return JsonResponse(host_.Call([&](session::Session& session) {
      const bool undo = route == "undo";
      if (undo ? !session.CanUndo() : !session.CanRedo()) {
        throw HttpError{409, std::string("nothing to ") + route, {}};
      }
      const std::string label = undo ? session.UndoLabel() : session.RedoLabel();
      undo ? session.Undo() : session.Redo();
      return json{{route, label}, {"revision", session.revision()}};
    }));
  }
  if (route == "simulation") {
    const json body = Body(request, {"action", "speed"});
    const std::string action = RequiredString(body, "action");
    const std::map<std::string, session::SimulationRequest> actions = {
        {"play", session::SimulationRequest::kPlay},
        {"pause", session::SimulationRequest::kPause},
        {"step", session::SimulationRequest::kStep},
        {"reset", session::SimulationRequest::kReset}};
    if (actions.count(action) == 0) {
      throw HttpError{400, "field 'action' must be 'play', 'pause', 'step' or 'reset'", {}};
    }
    std::optional<double> speed;
    if (body.contains("speed")) {
      if (!body["speed"].is_number() || body["speed"].get<double>() <= 0.0 ||
          body["speed"].get<double>() > 4.0) {
        throw HttpError{400, "field 'speed' must be a number in (0, 4]", {}};
      }
      speed = body["speed"].get<double>();
    }
    return JsonResponse(host_.Call([&](session::Session& session) {
      session.RequestSimulation(actions.at(action));
      if (speed) session.SetSimulationSpeed(*speed);
      return json{{"requested", action}};
    }));
  }

  throw HttpError{404, "no such route: " + request.path, {}};
}

// Execution: reading is open, deciding needs the operator token.
Response Api::Execution(const Request& request, const std::vector<std::string>& s) {
  const std::string route = s.size() > 1 ? s[1] : "";
  if (route == "execution") {
    if (s.size() == 2) {
      return JsonResponse(
          host_.Call([](session::Session& session) { return ExecutionStateJson(session); }));
    }
    const std::string& verb = s[2];
    if (verb == "journal") {
      const fs::path journal =
          host_.Call([](session::Session& session) { return session.execution().view().journal; });
      if (journal.empty()) throw HttpError{404, "no execution has a journal yet", {}};
      const execution::JournalReplay replay = execution::ReadJournal(journal);
      return JsonResponse(
          {{"file", journal.string()}, {"entries", replay.entries}, {"warning", replay.warning}});
    }
    RequireOperator(request, options_.token);
    const json body = Body(request, {"operator", "step", "plan_revision", "state_hash", "choice"});
    session::ExecutionDecision decision;
    decision.face = "web";
    decision.operator_name = StringField(body, "operator").value_or("");
    const auto refuse = [](const session::Session& session) {
      throw HttpError{409, LastError(session), {}};
    };
    if (verb == "start") {
      const std::string name = RequiredString(body, "operator");
      return JsonResponse(host_.Call([&](session::Session& session) {
        if (!session.StartExecution(name)) refuse(session);
        return ExecutionStateJson(session);
      }),
                          202);
    }
    if (verb == "approve" || verb == "reject") {
      decision.operator_name = RequiredString(body, "operator");
      decision.step = static_cast<int>(IntegerField(body, "step", 0, 1000).value_or(-1));
      if (*decision.step < 0) throw HttpError{400, "field 'step' is required", {}};
      decision.plan_revision = StringField(body, "plan_revision").value_or("");
      decision.state_hash = StringField(body, "state_hash").value_or("");
      if (verb == "approve" && (decision.plan_revision.empty() || decision.state_hash.empty())) {
        throw HttpError{
            400, "approve needs the 'plan_revision' and 'state_hash' of the placement shown", {}};
      }
    }
    if (verb == "approve") {
      return JsonResponse(host_.Call([&](session::Session& session) {
        if (!session.ApproveExecution(decision)) refuse(session);
        return ExecutionStateJson(session);
      }),
                          202);
    }
    if (verb == "reject") {
      execution::RejectChoice choice = execution::RejectChoice::kSkip;
      try {
        choice = execution::RejectChoiceFromString(StringField(body, "choice").value_or("skip"));
      } catch (const InputError& error) {
        throw HttpError{400, std::string("field 'choice': ") + error.what(), {}};
      }
      return JsonResponse(host_.Call([&](session::Session& session) {
        if (!session.RejectExecution(choice, decision)) refuse(session);
        return ExecutionStateJson(session);
      }),
                          202);
    }
    if (verb == "stop") {
      return JsonResponse(host_.Call([&](session::Session& session) {
        if (!session.execution().view().active) {
          throw HttpError{409, "no execution to stop", {}};
        }
        session.StopExecution();
        session.Info("Stopped by " +
                     (decision.operator_name.empty() ? std::string("the operator")
                                                     : decision.operator_name) +
                     " (web)");
        return ExecutionStateJson(session);
      }),
                          202);
    }
    return JsonResponse(host_.Call([&](session::Session& session) {
      if (!session.ResumeExecution()) refuse(session);
      return ExecutionStateJson(session);
    }),
                        202);
  }
  throw HttpError{404, "no such route: " + request.path, {}};
}

Response Api::Static(const Request& request) {
  if (request.method != "GET" && request.method != "HEAD") {
    throw HttpError{405,
                    "method " + request.method + " not allowed on " + request.path + ": use GET",
                    {{"Allow", "GET"}}};
  }
  if (options_.client_folder.empty() || !fs::exists(options_.client_folder / "index.html")) {
    throw HttpError{404,
                    "no such route: " + request.path +
                        " (the browser client is not built: run `make build`, which bundles "
                        "web/client)",
                    {}};
  }
  // Only files inside the bundled client: the decoded path, resolved, must
  // stay under its folder (no "..", no links out).
  const std::string relative = request.path == "/" ? "index.html" : request.path.substr(1);
  if (relative.find('\0') != std::string::npos || relative.find("..") != std::string::npos ||
      relative.find('\\') != std::string::npos) {
    throw HttpError{404, "no such file: " + request.path, {}};
  }
  std::error_code error;
  const fs::path root = fs::canonical(options_.client_folder, error);
  const fs::path file = fs::weakly_canonical(root / relative, error);
  const std::string root_text = root.string() + "/";
  if (error || file.string().rfind(root_text, 0) != 0 || !fs::is_regular_file(file)) {
    throw HttpError{404, "no such file: " + request.path, {}};
  }
  return Bytes(ReadFile(file), ContentTypeOf(file));
}

Response Api::Thumbnail(const std::string& stone_id) {
  if (!options_.renderer) {
    throw HttpError{
        501, "this server has no renderer: thumbnails need cairn serve's headless one", {}};
  }
  // The stone, shared with the session so it stays alive while drawn here.
  struct Found {
    std::shared_ptr<const std::vector<stones::Stone>> stones;
    const stones::Stone* stone = nullptr;
  };
  const Found found = host_.Call([&](session::Session& session) {
    return Found{session.shared_stones(), &StoneOrThrow(session, stone_id)};
  });
  {
    std::lock_guard<std::mutex> lock(thumbnails_mutex_);
    if (thumbnail_stones_ != found.stones) {  // the library or an override changed
      thumbnails_.clear();
      thumbnail_stones_ = found.stones;
    }
    const auto it = thumbnails_.find(stone_id);
    if (it != thumbnails_.end()) return Bytes(it->second, "image/png");
  }
  RenderPart part;
  part.name = stone_id;
  part.mesh = std::shared_ptr<const geometry::TriangleMesh>(found.stones, &found.stone->mesh);
  part.color = found.stone->color;
  ViewRequest view;
  view.width = view.height = 192;
  std::string png = options_.renderer({part}, view);
  std::lock_guard<std::mutex> lock(thumbnails_mutex_);
  if (thumbnail_stones_ == found.stones) thumbnails_[stone_id] = png;
  return Bytes(std::move(png), "image/png");
}

Response Api::RenderView(const Request& request) {
  if (!options_.renderer) {
    throw HttpError{
        501, "this server has no renderer: pictures need cairn serve's headless one", {}};
  }
  ViewRequest view;
  view.width = QueryInteger(request, "width", 960, 16, 3840);
  view.height = QueryInteger(request, "height", 640, 16, 2160);
  const auto preset = request.query.find("view");
  if (preset != request.query.end()) view.view = preset->second;
  if (view.view != "iso" && view.view != "front" && view.view != "side" && view.view != "top") {
    throw HttpError{400, "query 'view' must be iso, front, side or top", {}};
  }
  const std::vector<RenderPart> parts = host_.Call([](session::Session& session) {
    std::vector<RenderPart> out;
    const auto stones = session.shared_stones();
    for (int i = 0; i < static_cast<int>(session.placements().size()); ++i) {
      const planning::Placement& placement = session.placements()[static_cast<size_t>(i)];
      const stones::Stone* stone = session.FindStone(placement.stone_id);
      if (stone == nullptr || stone->mesh.empty()) continue;
      RenderPart part;
      part.name = placement.stone_id;
      part.mesh = std::shared_ptr<const geometry::TriangleMesh>(stones, &stone->mesh);
      part.pose = session.DisplayPose(i);
      part.color = stone->color;
      part.ghost = placement.status == planning::PlacementStatus::kProposed;
      out.push_back(part);
    }
    return out;
  });
  if (parts.empty()) throw HttpError{409, "the design has no stones to draw", {}};
  return Bytes(options_.renderer(parts, view), "image/png");
}

}  // namespace cairn::web
