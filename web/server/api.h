#pragma once

// The web console's API (docs/web-api.md): REST routes over the one design
// session (SessionHost), the WebSocket's policy and greeting, the operator
// token, and the bundled client's static files. A route only parses and
// checks the request, then records it in the session through
// SessionHost::Call — the session does the work, as in the studio.

#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"
#include "web/server/http_server.h"
#include "web/server/session_host.h"

namespace cairn::web {

/// One mesh to draw, for the renderer the application supplies.
struct RenderPart {
  std::string name;
  std::shared_ptr<const geometry::TriangleMesh> mesh;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector3f color{0.62f, 0.58f, 0.52f};
  bool ghost = false;  ///< a proposal
};

/// What to draw: size in pixels and a view preset ("iso", "front", "side", "top").
struct ViewRequest {
  int width = 960;
  int height = 640;
  std::string view = "iso";
};

/// Renders parts to PNG bytes. cairn_web links no GL, so the application
/// (cairn serve) supplies one over the project's renderer, headless.
/// @throws InputError for a view it does not know.
using SceneRenderer =
    std::function<std::string(const std::vector<RenderPart>& parts, const ViewRequest& view)>;

struct ApiOptions {
  /// The operator's bearer token: approve, reject, stop, resume and start
  /// need "Authorization: Bearer <token>". Must not be empty.
  std::string token;
  /// The bundled client (web/client/dist); "/" serves its index.html. Empty
  /// or missing: "/" answers 404 saying the client is not built.
  std::filesystem::path client_folder;
  /// Empty: the picture routes answer 501 naming what is missing.
  SceneRenderer renderer;
  /// Where the server listens, for the WebSocket's Origin check.
  std::string bind_address = "127.0.0.1";
};

class Api {
 public:
  /// @throws InputError when options.token is empty.
  Api(SessionHost& host, ApiOptions options);

  /// Answers one request (any request thread). Every refusal is a JSON
  /// error with the documented 4xx.
  Response Dispatch(const Request& request);
  /// The WebSocket's Origin check: a browser page from this server only
  /// (same host:port); a client that sends no Origin (not a browser) passes.
  bool AcceptWebSocket(const std::string& origin, const std::string& host) const;
  /// What a new WebSocket viewer gets first: the full state.
  std::vector<std::string> Greeting() const;

  /// The routes as Server's handlers.
  Handlers MakeHandlers();

 private:
  Response Route(const Request& request);  // checks route and method, then one of:
  Response Read(const Request& request, const std::vector<std::string>& segments);
  Response Jobs(const Request& request, const std::vector<std::string>& segments);
  Response Edit(const Request& request, const std::vector<std::string>& segments);
  Response Execution(const Request& request, const std::vector<std::string>& segments);
  Response Static(const Request& request);
  Response Thumbnail(const std::string& stone_id);
  Response RenderView(const Request& request);

  SessionHost& host_;
  ApiOptions options_;
  std::mutex thumbnails_mutex_;
  std::map<std::string, std::string> thumbnails_;  ///< stone id → PNG, of thumbnail_stones_
  std::shared_ptr<const std::vector<stones::Stone>> thumbnail_stones_;
};

/// A random 32-byte token as 64 hex digits, from the OS's entropy.
std::string GenerateToken();
/// The token in `file` (first line, trimmed), or, when `file` does not exist,
/// a new one written there readable by the user only (0600); `created` says
/// which. @throws InputError naming the file when it is unreadable, empty, or
/// readable by others.
std::string LoadOrCreateToken(const std::filesystem::path& file, bool* created);

}  // namespace cairn::web
