#pragma once

// A plain HTTP/1.1 and WebSocket client over civetweb's client API: what
// `cairn bench serve` loads the server with and what the web tests talk to a
// real server with (no mock between them).

#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <vector>

struct mg_connection;

namespace cairn::web {

struct HttpResult {
  int status = 0;                              ///< 0 when no answer came (then `error` says why)
  std::map<std::string, std::string> headers;  ///< names lower-case
  std::string body;
  std::string error;
};

/// One request on a fresh connection to 127.0.0.1:`port`. `raw_headers` are
/// sent as given ("Name: value" each); Content-Length is added for a body
/// unless `raw_headers` holds one. Never throws: a failure is in `error`.
HttpResult Fetch(int port, const std::string& method, const std::string& path,
                 const std::string& body = "", const std::vector<std::string>& raw_headers = {},
                 int timeout_ms = 10000);

/// A WebSocket viewer of /ws on 127.0.0.1:`port`, collecting the text
/// messages the server sends. `origin` is sent as the Origin header ("" :
/// none, as a non-browser client).
class WebSocketViewer {
 public:
  WebSocketViewer(int port, const std::string& origin = "");
  ~WebSocketViewer();
  WebSocketViewer(const WebSocketViewer&) = delete;
  WebSocketViewer& operator=(const WebSocketViewer&) = delete;

  bool connected() const { return connection_ != nullptr; }
  const std::string& error() const { return error_; }
  /// Sends one text message (the server ignores what viewers say, up to its limit).
  bool Send(const std::string& text);
  /// Every message so far.
  std::vector<std::string> messages() const;
  /// Waits until `count` messages arrived or the server closed; true when they did.
  bool WaitForMessages(size_t count, int timeout_ms) const;
  /// Waits until the server closed the connection.
  bool WaitForClose(int timeout_ms) const;

 private:
  static int OnData(mg_connection* connection, int bits, char* data, size_t length, void* self);
  static void OnClose(const mg_connection* connection, void* self);
  mg_connection* connection_ = nullptr;
  std::string error_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::vector<std::string> messages_;
  bool closed_ = false;
};

}  // namespace cairn::web
