#pragma once

// Cairn's HTTP and WebSocket server on civetweb: the transport only. It reads
// each request (size-limited), hands it to a Dispatch function and writes the
// answer with the security headers; it keeps the WebSocket viewers and sends
// them messages. What the routes mean is the web API's (web/server/api.h).

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace cairn::web {

/// Where and how the server listens, and what it accepts.
struct ServerOptions {
  /// Interface to bind. Loopback by default: exposing the robot's server to a
  /// network is a deliberate choice, not a default.
  std::string bind_address = "127.0.0.1";
  /// TCP port; 0 picks a free one (read it back with Server::port()).
  int port = 0;
  /// civetweb's request threads. Long work never runs on them (the session
  /// loop and its jobs do it), so a few serve many clients.
  int worker_threads = 8;
  /// Largest request body accepted; a larger one is answered 413 unread.
  std::size_t max_body_bytes = 1 << 20;
  /// Largest WebSocket message accepted from a client (viewers only listen);
  /// a larger one closes the connection with 1009 "message too big".
  std::size_t max_websocket_message_bytes = 4096;
};

/// One HTTP request as the API sees it.
struct Request {
  std::string method;                          ///< "GET", "POST", …
  std::string path;                            ///< decoded, without the query
  std::map<std::string, std::string> query;    ///< ?a=1&b=2, decoded
  std::map<std::string, std::string> headers;  ///< names lower-case
  std::string body;
  std::string remote_address;
  std::string Header(const std::string& lower_name) const {
    const auto it = headers.find(lower_name);
    return it == headers.end() ? std::string() : it->second;
  }
};

/// The answer. JSON unless `content_type` says otherwise.
struct Response {
  int status = 200;
  std::string content_type = "application/json; charset=utf-8";
  std::string body;
  std::map<std::string, std::string> headers;  ///< extra, e.g. Allow
};

/// "{"error": message, "status": status}" with that status.
Response JsonError(int status, const std::string& message);

/// The routes and the WebSocket's policy, as the server calls them. Every
/// function may run on any request thread, concurrently.
struct Handlers {
  /// Answers one request. Exceptions become a 500 JSON error.
  std::function<Response(const Request&)> dispatch;
  /// Whether a WebSocket upgrade from this Origin header (and Host) may
  /// proceed. Unset: any.
  std::function<bool(const std::string& origin, const std::string& host)> accept_websocket;
  /// The messages a new viewer gets first (the full state), in order.
  std::function<std::vector<std::string>()> websocket_greeting;
};

class Server {
 public:
  /// Starts listening at once. Without handlers it answers only
  /// `GET /healthz` (200 {"status":"ok","service":"cairn","version":"…"});
  /// with them, /healthz stays and every other path goes to dispatch; the
  /// WebSocket is at /ws.
  /// @throws cairn::EnvironmentError naming the address when it cannot bind.
  explicit Server(const ServerOptions& options = {}, Handlers handlers = {});
  /// Closes the viewers, stops and joins the request threads.
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The port actually bound.
  int port() const;
  /// "http://ADDRESS:PORT" (127.0.0.1 when bound to every interface).
  std::string url() const;

  /// Sends `text` to every WebSocket viewer as one text message. Thread safe.
  void Broadcast(const std::string& text);
  /// WebSocket viewers connected now.
  int viewers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::web
