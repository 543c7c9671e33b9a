#include "web/server/http_client.h"

#include <civetweb.h>

#include <algorithm>
#include <cctype>
#include <chrono>

namespace cairn::web {

HttpResult Fetch(int port, const std::string& method, const std::string& path,
                 const std::string& body, const std::vector<std::string>& raw_headers,
                 int timeout_ms) {
  HttpResult result;
  char error[256] = "";
  mg_connection* connection = mg_connect_client("127.0.0.1", port, 0, error, sizeof error);
  if (connection == nullptr) {
    result.error =
        std::string("cannot connect to 127.0.0.1:") + std::to_string(port) + ": " + error;
    return result;
  }
  std::string request = method + " " + path +
                        " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                        "\r\nConnection: close\r\n";
  bool has_length = false;
  for (const std::string& header : raw_headers) {
    request += header + "\r\n";
    std::string lower = header.substr(0, header.find(':'));
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    has_length = has_length || lower == "content-length";
  }
  if (!has_length && (!body.empty() || method == "POST" || method == "PATCH" || method == "PUT")) {
    request += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  }
  request += "\r\n";
  mg_write(connection, request.data(), request.size());
  if (!body.empty()) mg_write(connection, body.data(), body.size());
  if (mg_get_response(connection, error, sizeof error, timeout_ms) < 0) {
    result.error = std::string("no response to ") + method + " " + path + ": " + error;
    mg_close_connection(connection);
    return result;
  }
  const mg_response_info* info = mg_get_response_info(connection);
  result.status = info->status_code;
  for (int i = 0; i < info->num_headers; ++i) {
    std::string name = info->http_headers[i].name;
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    result.headers[name] = info->http_headers[i].value;
  }
  char buffer[16384];
  int read = 0;
  while ((read = mg_read(connection, buffer, sizeof buffer)) > 0) {
    result.body.append(buffer, static_cast<size_t>(read));
  }
  mg_close_connection(connection);
  return result;
}

WebSocketViewer::WebSocketViewer(int port, const std::string& origin) {
  char error[256] = "";
  connection_ =
      mg_connect_websocket_client("127.0.0.1", port, 0, error, sizeof error, "/ws",
                                  origin.empty() ? nullptr : origin.c_str(), OnData, OnClose, this);
  if (connection_ == nullptr) error_ = error[0] != '\0' ? error : "the upgrade was refused";
}

WebSocketViewer::~WebSocketViewer() {
  if (connection_ != nullptr) mg_close_connection(connection_);
}

bool WebSocketViewer::Send(const std::string& text) {
  return connection_ != nullptr && mg_websocket_client_write(connection_, MG_WEBSOCKET_OPCODE_TEXT,
                                                             text.data(), text.size()) > 0;
}

std::vector<std::string> WebSocketViewer::messages() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return messages_;
}

bool WebSocketViewer::WaitForMessages(size_t count, int timeout_ms) const {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                    [&] { return messages_.size() >= count || closed_; });
  return messages_.size() >= count;
}

bool WebSocketViewer::WaitForClose(int timeout_ms) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return changed_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return closed_; });
}

int WebSocketViewer::OnData(mg_connection*, int bits, char* data, size_t length, void* self) {
  auto& viewer = *static_cast<WebSocketViewer*>(self);
  const int opcode = bits & 0x0f;
  if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return 0;
  if (opcode == MG_WEBSOCKET_OPCODE_TEXT) {
    std::lock_guard<std::mutex> lock(viewer.mutex_);
    viewer.messages_.emplace_back(data, length);
    viewer.changed_.notify_all();
  }
  return 1;
}

void WebSocketViewer::OnClose(const mg_connection*, void* self) {
  auto& viewer = *static_cast<WebSocketViewer*>(self);
  std::lock_guard<std::mutex> lock(viewer.mutex_);
  viewer.closed_ = true;
  viewer.changed_.notify_all();
}

}  // namespace cairn::web
