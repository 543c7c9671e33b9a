#include "web/server/http_server.h"

#include <civetweb.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/core/version.h"

namespace cairn::web {

namespace {

// Sent with every answer: no inline script or foreign origin may run in the
// console's page, no other site may frame it (clickjacking an Approve
// button), and browsers must not guess content types.
constexpr const char* kSecurityHeaders[][2] = {
    {"Content-Security-Policy",
     "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
     "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'"},
    {"X-Content-Type-Options", "nosniff"},
    {"X-Frame-Options", "DENY"},
    {"Referrer-Policy", "no-referrer"},
    {"Cache-Control", "no-store"},
};

void Send(mg_connection* connection, const Response& response) {
  mg_response_header_start(connection, response.status);
  mg_response_header_add(connection, "Content-Type", response.content_type.c_str(), -1);
  mg_response_header_add(connection, "Content-Length", std::to_string(response.body.size()).c_str(),
                         -1);
  for (const auto& header : kSecurityHeaders) {
    if (response.headers.count(header[0]) == 0) {
      mg_response_header_add(connection, header[0], header[1], -1);
    }
  }
  for (const auto& [name, value] : response.headers) {
    mg_response_header_add(connection, name.c_str(), value.c_str(), -1);
  }
  mg_response_header_send(connection);
  if (!response.body.empty()) mg_write(connection, response.body.data(), response.body.size());
}

std::string Decode(const char* text, size_t length, bool form) {
  std::string out(length + 1, '\0');
  const int written = mg_url_decode(text, static_cast<int>(length), out.data(),
                                    static_cast<int>(out.size()), form ? 1 : 0);
  out.resize(written < 0 ? 0 : static_cast<size_t>(written));
  return out;
}

std::map<std::string, std::string> ParseQuery(const char* query) {
  std::map<std::string, std::string> out;
  if (query == nullptr) return out;
  const std::string text = query;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('&', start);
    if (end == std::string::npos) end = text.size();
    const std::string pair = text.substr(start, end - start);
    if (!pair.empty()) {
      const size_t equals = pair.find('=');
      const std::string key = pair.substr(0, equals);
      const std::string value = equals == std::string::npos ? "" : pair.substr(equals + 1);
      out[Decode(key.data(), key.size(), true)] = Decode(value.data(), value.size(), true);
    }
    start = end + 1;
  }
  return out;
}

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::once_flag library_initialised;

}  // namespace

Response JsonError(int status, const std::string& message) {
  Response response;
  response.status = status;
  response.body = DumpJson(nlohmann::json{{"error", message}, {"status", status}});
  return response;
}

struct Server::Impl {
  ServerOptions options;
  Handlers handlers;
  mg_context* context = nullptr;
  int port = 0;
  mutable std::mutex viewers_mutex;
  std::set<mg_connection*> viewers;

  // Reads the request (its body only up to the limit) into a Request, or
  // answers it with the 4xx that says why it cannot be read.
  bool ReadRequest(mg_connection* connection, Request* request, Response* refusal) const {
    const mg_request_info* info = mg_get_request_info(connection);
    request->method = info->request_method != nullptr ? info->request_method : "";
    request->path = info->local_uri != nullptr ? info->local_uri : "/";
    request->query = ParseQuery(info->query_string);
    request->remote_address = info->remote_addr;
    for (int i = 0; i < info->num_headers; ++i) {
      request->headers[Lower(info->http_headers[i].name)] = info->http_headers[i].value;
    }
    const long long declared = info->content_length;
    if (declared > static_cast<long long>(options.max_body_bytes)) {
      *refusal = JsonError(413, "request body of " + std::to_string(declared) +
                                    " bytes is over the limit of " +
                                    std::to_string(options.max_body_bytes));
      refusal->headers["Connection"] = "close";
      return false;
    }
    char buffer[16384];
    for (;;) {
      const int read = mg_read(connection, buffer, sizeof buffer);
      if (read <= 0) break;
      request->body.append(buffer, static_cast<size_t>(read));
      if (request->body.size() > options.max_body_bytes) {
        *refusal = JsonError(413, "request body is over the limit of " +
                                      std::to_string(options.max_body_bytes) + " bytes");
        refusal->headers["Connection"] = "close";
        return false;
      }
    }
    return true;
  }

  static int HandleHealth(mg_connection* connection, void*) {
    const mg_request_info* request = mg_get_request_info(connection);
    if (std::string(request->request_method) != "GET") {
      Response refusal = JsonError(405, "method not allowed: use GET /healthz");
      refusal.headers["Allow"] = "GET";
      Send(connection, refusal);
      return 405;
    }
    Response response;
    response.body =
        DumpJson(nlohmann::json{{"status", "ok"}, {"service", "cairn"}, {"version", Version()}});
    Send(connection, response);
    return 200;
  }

  static int HandleAny(mg_connection* connection, void* data) {
    Impl& impl = *static_cast<Impl*>(data);
    Request request;
    Response response;
    if (!impl.handlers.dispatch) {
      response = JsonError(
          404, "no such route: " + std::string(mg_get_request_info(connection)->local_uri));
    } else if (impl.ReadRequest(connection, &request, &response)) {
      try {
        response = impl.handlers.dispatch(request);
      } catch (const std::exception& error) {
        response = JsonError(500, std::string("internal error: ") + error.what());
      }
    }
    Send(connection, response);
    return response.status;
  }

  static int WebSocketConnect(const mg_connection* connection, void* data) {
    const Impl& impl = *static_cast<const Impl*>(data);
    if (!impl.handlers.accept_websocket) return 0;
    const char* origin = mg_get_header(connection, "Origin");
    const char* host = mg_get_header(connection, "Host");
    return impl.handlers.accept_websocket(origin ? origin : "", host ? host : "") ? 0 : 1;
  }

  static void WebSocketReady(mg_connection* connection, void* data) {
    Impl& impl = *static_cast<Impl*>(data);
    // Under the viewers' lock: no broadcast can come between the greeting
    // (the full state) and the viewer's first change message.
    std::lock_guard<std::mutex> lock(impl.viewers_mutex);
    if (impl.handlers.websocket_greeting) {
      for (const std::string& text : impl.handlers.websocket_greeting()) {
        mg_websocket_write(connection, MG_WEBSOCKET_OPCODE_TEXT, text.data(), text.size());
      }
    }
    impl.viewers.insert(connection);
  }

  static int WebSocketData(mg_connection* connection, int bits, char*, size_t length, void* data) {
    const Impl& impl = *static_cast<const Impl*>(data);
    const int opcode = bits & 0x0f;
    if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return 0;
    if (length > impl.options.max_websocket_message_bytes) {
      // RFC 6455 §7.4.1: 1009, the message is too big to process.
      const char close_frame[] = {'\x03', '\xf1', 'm', 'e', 's', 's', 'a', 'g', 'e',
                                  ' ',    't',    'o', 'o', ' ', 'b', 'i', 'g'};
      mg_websocket_write(connection, MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, close_frame,
                         sizeof close_frame);
      return 0;
    }
    return 1;  // viewers only listen; what they send is ignored
  }

  static void WebSocketClose(const mg_connection* connection, void* data) {
    Impl& impl = *static_cast<Impl*>(data);
    std::lock_guard<std::mutex> lock(impl.viewers_mutex);
    impl.viewers.erase(const_cast<mg_connection*>(connection));
  }
};

Server::Server(const ServerOptions& options, Handlers handlers) : impl_(std::make_unique<Impl>()) {
  std::call_once(library_initialised, [] { mg_init_library(MG_FEATURES_WEBSOCKET); });
  impl_->options = options;
  impl_->handlers = std::move(handlers);
  const std::string listening = options.bind_address + ":" + std::to_string(options.port);
  const std::string threads = std::to_string(options.worker_threads);
  const char* config[] = {"listening_ports",
                          listening.c_str(),
                          "num_threads",
                          threads.c_str(),
                          "enable_keep_alive",
                          "yes",
                          "request_timeout_ms",
                          "10000",
                          "websocket_timeout_ms",
                          "3600000",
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
  mg_set_request_handler(impl_->context, "/healthz$", Impl::HandleHealth, nullptr);
  mg_set_websocket_handler(impl_->context, "/ws$", Impl::WebSocketConnect, Impl::WebSocketReady,
                           Impl::WebSocketData, Impl::WebSocketClose, impl_.get());
  mg_set_request_handler(impl_->context, "/", Impl::HandleAny, impl_.get());
}

Server::~Server() {
  if (impl_->context == nullptr) return;
  // civetweb's listening thread polls its sockets 2 s at a time and notices
  // mg_stop only then; a connection wakes it at once.
  const std::string address = impl_->options.bind_address == "0.0.0.0"
                                  ? std::string("127.0.0.1")
                                  : impl_->options.bind_address;
  const int port = impl_->port;
  std::thread waker([address, port] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    char error[128] = "";
    if (mg_connection* c = mg_connect_client(address.c_str(), port, 0, error, sizeof error)) {
      mg_close_connection(c);
    }
  });
  mg_stop(impl_->context);
  waker.join();
}

int Server::port() const {
  return impl_->port;
}

std::string Server::url() const {
  const std::string& address = impl_->options.bind_address;
  const std::string host = address.empty() || address == "0.0.0.0" ? "127.0.0.1" : address;
  return "http://" + host + ":" + std::to_string(impl_->port);
}

void Server::Broadcast(const std::string& text) {
  std::lock_guard<std::mutex> lock(impl_->viewers_mutex);
  for (mg_connection* connection : impl_->viewers) {
    mg_websocket_write(connection, MG_WEBSOCKET_OPCODE_TEXT, text.data(), text.size());
  }
}

int Server::viewers() const {
  std::lock_guard<std::mutex> lock(impl_->viewers_mutex);
  return static_cast<int>(impl_->viewers.size());
}

}  // namespace cairn::web
