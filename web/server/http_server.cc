#include "web/server/http_server.h"

#include <civetweb.h>

#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "engine/core/error.h"
#include "engine/core/version.h"

namespace cairn::web {

namespace {

void SendJson(mg_connection* connection, int status, const nlohmann::json& body) {
  const std::string text = body.dump();
  mg_response_header_start(connection, status);
  mg_response_header_add(connection, "Content-Type", "application/json; charset=utf-8", -1);
  mg_response_header_add(connection, "Content-Length", std::to_string(text.size()).c_str(), -1);
  mg_response_header_send(connection);
  mg_write(connection, text.data(), text.size());
}

void SendJsonError(mg_connection* connection, int status, const std::string& message) {
  SendJson(connection, status, {{"error", message}});
}

int HandleHealth(mg_connection* connection, void*) {
  const mg_request_info* request = mg_get_request_info(connection);
  if (std::string(request->request_method) != "GET") {
    SendJsonError(connection, 405, "method not allowed: use GET /healthz");
    return 405;
  }
  SendJson(connection, 200, {{"status", "ok"}, {"service", "cairn"}, {"version", Version()}});
  return 200;
}

int HandleNotFound(mg_connection* connection, void*) {
  const mg_request_info* request = mg_get_request_info(connection);
  SendJsonError(connection, 404, std::string("no such route: ") + request->local_uri);
  return 404;
}

std::once_flag library_initialised;

}  // namespace

struct Server::Impl {
  mg_context* context = nullptr;
  int port = 0;
};

Server::Server(const ServerOptions& options) : impl_(std::make_unique<Impl>()) {
  std::call_once(library_initialised, [] { mg_init_library(0); });
  const std::string listening = options.bind_address + ":" + std::to_string(options.port);
  const std::string threads = std::to_string(options.worker_threads);
  const char* config[] = {"listening_ports", listening.c_str(), "num_threads", threads.c_str(),
                          nullptr};
  mg_callbacks callbacks{};
  callbacks.log_message = [](const mg_connection*, const char*) { return 1; };  // quiet
  impl_->context = mg_start(&callbacks, nullptr, config);
  if (impl_->context == nullptr) {
    throw EnvironmentError("web server: cannot listen on " + listening +
                           " (address in use or not available)");
  }
  mg_server_port ports[4];
  const int count = mg_get_server_ports(impl_->context, 4, ports);
  if (count < 1) {
    mg_stop(impl_->context);
    throw EnvironmentError("web server: started but reports no listening port for " + listening);
  }
  impl_->port = ports[0].port;
  mg_set_request_handler(impl_->context, "/healthz$", HandleHealth, nullptr);
  mg_set_request_handler(impl_->context, "/", HandleNotFound, nullptr);
}

Server::~Server() {
  if (impl_->context != nullptr) mg_stop(impl_->context);
}

int Server::port() const {
  return impl_->port;
}

std::string Server::url() const {
  return "http://127.0.0.1:" + std::to_string(impl_->port);
}

}  // namespace cairn::web
