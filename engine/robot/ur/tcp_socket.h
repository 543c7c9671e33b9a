#pragma once

// The few TCP operations the UR driver and the emulator need, over POSIX
// sockets (engine/robot/ur is the only engine folder that opens sockets).
// Every failure throws ConnectionError with one line naming the address and
// what went wrong ("127.0.0.1:30004: connection refused", "port 30004 on
// 127.0.0.1 is in use").

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace cairn::robot::ur {

/// A socket operation failed or the peer went away; what() is one line.
class ConnectionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One connected TCP stream. Movable, not copyable; closes on destruction.
class TcpStream {
 public:
  TcpStream() = default;
  explicit TcpStream(int fd, std::string peer) : fd_(fd), peer_(std::move(peer)) {}
  ~TcpStream();
  TcpStream(TcpStream&& other) noexcept;
  TcpStream& operator=(TcpStream&& other) noexcept;
  TcpStream(const TcpStream&) = delete;
  TcpStream& operator=(const TcpStream&) = delete;

  /// Connects within `timeout`. @throws ConnectionError ("HOST:PORT: connection refused").
  static TcpStream Connect(const std::string& host, int port, std::chrono::milliseconds timeout);

  bool open() const { return fd_ >= 0; }
  const std::string& peer() const { return peer_; }
  /// Sends every byte. @throws ConnectionError when the peer closed.
  void SendAll(const void* data, size_t size);
  void SendAll(const std::string& text) { SendAll(text.data(), text.size()); }
  /// Waits up to `timeout` for bytes and appends what arrived (at most 64 KiB)
  /// to `buffer`. Returns false on timeout. @throws ConnectionError when the
  /// peer closed or the socket failed.
  bool ReceiveSome(std::vector<std::uint8_t>& buffer, std::chrono::milliseconds timeout);
  /// Gives up a send that cannot proceed for `timeout` (the peer stopped
  /// reading): SendAll then throws ConnectionError.
  void SetSendTimeout(std::chrono::milliseconds timeout);
  /// Closes now (a second Close does nothing). Not while another thread uses
  /// the stream: Shutdown wakes it first.
  void Close();
  /// Shuts the stream down without releasing the descriptor, waking a thread
  /// blocked in ReceiveSome.
  void Shutdown();

 private:
  int fd_ = -1;
  std::string peer_;
};

/// A listening socket on HOST:PORT (PORT 0: the system picks one).
class TcpListener {
 public:
  /// @throws ConnectionError ("port 30004 on 127.0.0.1 is in use", "127.0.0.x:
  ///   not an IPv4 address").
  TcpListener(const std::string& host, int port);
  ~TcpListener();
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;

  int port() const { return port_; }
  /// Waits up to `timeout` for a client; an unopened stream on timeout.
  TcpStream Accept(std::chrono::milliseconds timeout);
  void Close();

 private:
  int fd_ = -1;
  int port_ = 0;
  std::string host_;
};

}  // namespace cairn::robot::ur
