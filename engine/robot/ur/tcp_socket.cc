#include "engine/robot/ur/tcp_socket.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace cairn::robot::ur {
namespace {

std::string Address(const std::string& host, int port) {
  return host + ":" + std::to_string(port);
}

sockaddr_in Resolve(const std::string& host, int port) {
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &address.sin_addr) == 1) return address;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(host.c_str(), nullptr, &hints, &found) != 0 || found == nullptr) {
    throw ConnectionError(host + ": unknown host");
  }
  address.sin_addr = reinterpret_cast<sockaddr_in*>(found->ai_addr)->sin_addr;
  freeaddrinfo(found);
  return address;
}

}  // namespace

TcpStream::~TcpStream() {
  Close();
}

TcpStream::TcpStream(TcpStream&& other) noexcept : fd_(other.fd_), peer_(std::move(other.peer_)) {
  other.fd_ = -1;
}

TcpStream& TcpStream::operator=(TcpStream&& other) noexcept {
  if (this != &other) {
    Close();
    fd_ = other.fd_;
    peer_ = std::move(other.peer_);
    other.fd_ = -1;
  }
  return *this;
}

TcpStream TcpStream::Connect(const std::string& host, int port, std::chrono::milliseconds timeout) {
  const std::string where = Address(host, port);
  if (port <= 0 || port > 65535) throw ConnectionError(where + ": not a TCP port");
  const sockaddr_in address = Resolve(host, port);
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw ConnectionError(where + ": " + std::strerror(errno));
  // Non-blocking connect, so that an unreachable controller costs `timeout`,
  // not the kernel's minutes.
  const int flags = fcntl(fd, F_GETFL, 0);
  fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  int result = connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address);
  if (result < 0 && errno == EINPROGRESS) {
    pollfd waiting{fd, POLLOUT, 0};
    result = poll(&waiting, 1, static_cast<int>(timeout.count()));
    if (result == 0) {
      close(fd);
      throw ConnectionError(where + ": no answer within " + std::to_string(timeout.count()) +
                            " ms");
    }
    int error = 0;
    socklen_t length = sizeof error;
    getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &length);
    if (error != 0) {
      close(fd);
      throw ConnectionError(where + ": " +
                            (error == ECONNREFUSED ? "connection refused" : std::strerror(error)));
    }
  } else if (result < 0) {
    const int error = errno;
    close(fd);
    throw ConnectionError(where + ": " + std::strerror(error));
  }
  fcntl(fd, F_SETFL, flags);
  // RTDE and the dashboard are request/response with small packets: Nagle's
  // delay would add up to 40 ms to every answer.
  const int on = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, sizeof on);
  return TcpStream(fd, where);
}

void TcpStream::SendAll(const void* data, size_t size) {
  if (fd_ < 0) throw ConnectionError(peer_ + ": not connected");
  const auto* bytes = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t sent = send(fd_, bytes, size, MSG_NOSIGNAL);
    if (sent < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) {
        throw ConnectionError(peer_ + ": the peer stopped reading (send timed out)");
      }
      throw ConnectionError(peer_ + ": connection lost (" + std::strerror(errno) + ")");
    }
    bytes += sent;
    size -= static_cast<size_t>(sent);
  }
}

bool TcpStream::ReceiveSome(std::vector<std::uint8_t>& buffer, std::chrono::milliseconds timeout) {
  if (fd_ < 0) throw ConnectionError(peer_ + ": not connected");
  pollfd waiting{fd_, POLLIN, 0};
  const int ready = poll(&waiting, 1, static_cast<int>(timeout.count()));
  if (ready == 0) return false;
  if (ready < 0) {
    if (errno == EINTR) return false;
    throw ConnectionError(peer_ + ": " + std::strerror(errno));
  }
  std::uint8_t chunk[65536];
  const ssize_t got = recv(fd_, chunk, sizeof chunk, 0);
  if (got == 0) throw ConnectionError(peer_ + ": connection closed by the peer");
  if (got < 0) {
    if (errno == EINTR || errno == EAGAIN) return false;
    throw ConnectionError(peer_ + ": connection lost (" + std::strerror(errno) + ")");
  }
  buffer.insert(buffer.end(), chunk, chunk + got);
  return true;
}

void TcpStream::SetSendTimeout(std::chrono::milliseconds timeout) {
  if (fd_ < 0) return;
  timeval limit{};
  limit.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  limit.tv_usec = static_cast<suseconds_t>((timeout.count() % 1000) * 1000);
  setsockopt(fd_, SOL_SOCKET, SO_SNDTIMEO, &limit, sizeof limit);
}

void TcpStream::Shutdown() {
  if (fd_ >= 0) shutdown(fd_, SHUT_RDWR);
}

void TcpStream::Close() {
  if (fd_ >= 0) {
    shutdown(fd_, SHUT_RDWR);
    close(fd_);
    fd_ = -1;
  }
}

TcpListener::TcpListener(const std::string& host, int port) : host_(host) {
  if (port < 0 || port > 65535) throw ConnectionError(Address(host, port) + ": not a TCP port");
  const sockaddr_in address = Resolve(host, port);
  fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw ConnectionError(Address(host, port) + ": " + std::strerror(errno));
  // A restarted emulator must be able to take its port back at once, as a
  // rebooted controller does.
  const int on = 1;
  setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &on, sizeof on);
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) < 0) {
    const int error = errno;
    close(fd_);
    fd_ = -1;
    if (error == EADDRINUSE) {
      throw ConnectionError("port " + std::to_string(port) + " on " + host + " is in use");
    }
    throw ConnectionError(Address(host, port) + ": cannot listen (" + std::strerror(error) + ")");
  }
  listen(fd_, 8);
  sockaddr_in bound{};
  socklen_t length = sizeof bound;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &length);
  port_ = ntohs(bound.sin_port);
}

TcpListener::~TcpListener() {
  Close();
}

void TcpListener::Close() {
  if (fd_ >= 0) {
    shutdown(fd_, SHUT_RDWR);
    close(fd_);
    fd_ = -1;
  }
}

TcpStream TcpListener::Accept(std::chrono::milliseconds timeout) {
  if (fd_ < 0) return {};
  pollfd waiting{fd_, POLLIN, 0};
  if (poll(&waiting, 1, static_cast<int>(timeout.count())) <= 0) return {};
  sockaddr_in peer{};
  socklen_t length = sizeof peer;
  const int fd = accept4(fd_, reinterpret_cast<sockaddr*>(&peer), &length, SOCK_CLOEXEC);
  if (fd < 0) return {};
  const int on = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, sizeof on);
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &peer.sin_addr, text, sizeof text);
  return TcpStream(fd, std::string(text) + ":" + std::to_string(ntohs(peer.sin_port)));
}

}  // namespace cairn::robot::ur
