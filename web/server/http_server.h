#pragma once

#include <memory>
#include <string>

namespace cairn::web {

/// Where and how the server listens.
struct ServerOptions {
  /// Interface to bind. Loopback by default: exposing the robot's server to a
  /// network is a deliberate choice, not a default.
  std::string bind_address = "127.0.0.1";
  /// TCP port; 0 picks a free one (read it back with Server::port()).
  int port = 0;
  int worker_threads = 4;
};

/// Cairn's HTTP server on civetweb. Routes:
///   GET /healthz -> 200 {"status":"ok","service":"cairn","version":"…"}
/// Unknown routes answer 404 with a JSON error body.
class Server {
 public:
  /// Starts listening at once.
  /// @throws cairn::EnvironmentError naming the address when it cannot bind.
  explicit Server(const ServerOptions& options = {});
  /// Stops and joins the worker threads.
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The port actually bound.
  int port() const;
  /// "http://127.0.0.1:PORT"
  std::string url() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::web
