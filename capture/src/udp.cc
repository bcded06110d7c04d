#include "mimic/capture/udp.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>

namespace mimic::capture {
namespace {

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

}  // namespace

Result<UdpEndpoint> UdpEndpoint::Parse(std::string_view text) {
  std::string_view rest = text;
  if (rest.starts_with("udp://")) rest.remove_prefix(6);
  const size_t colon = rest.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == rest.size()) {
    return InvalidArgument("'" + std::string(text) + "': expected udp://HOST:PORT");
  }
  unsigned port = 0;
  const std::string_view port_text = rest.substr(colon + 1);
  const auto parsed = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (parsed.ec != std::errc() || parsed.ptr != port_text.data() + port_text.size() || port > 65535) {
    return InvalidArgument("'" + std::string(text) + "': the port must be a number from 0 to 65535");
  }
  return UdpEndpoint{std::string(rest.substr(0, colon)), uint16_t(port)};
}

std::string UdpEndpoint::ToString() const { return "udp://" + host + ":" + std::to_string(port); }

Result<in_addr> ResolveIpv4(const std::string& host) {
  in_addr address{};
  if (inet_pton(AF_INET, host.c_str(), &address) == 1) return address;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (rc != 0 || found == nullptr) {
    return NotFound("cannot resolve host '" + host + "': " + gai_strerror(rc));
  }
  address = reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr;
  freeaddrinfo(found);
  return address;
}

Result<sockaddr_in> ResolveEndpoint(const UdpEndpoint& endpoint) {
  auto address = ResolveIpv4(endpoint.host);
  if (!address.ok()) return address.status();
  sockaddr_in out{};
  out.sin_family = AF_INET;
  out.sin_port = htons(endpoint.port);
  out.sin_addr = *address;
  return out;
}

std::string AddressToString(const sockaddr_in& address) {
  char text[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &address.sin_addr, text, sizeof text);
  return std::string(text) + ":" + std::to_string(ntohs(address.sin_port));
}

bool IsMulticast(const in_addr& address) { return IN_MULTICAST(ntohl(address.s_addr)); }

Status UdpSocketOptions::Validate() const {
  if (receive_buffer_bytes < 0) return InvalidArgument("udp: receive_buffer_bytes must be >= 0");
  return Status::Ok();
}

Result<UdpSocket> UdpSocket::Bind(const std::string& local_ip,
                                  uint16_t port,
                                  const UdpSocketOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  auto local = ResolveIpv4(local_ip);
  if (!local.ok()) return local.status();
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return IoError(Errno("udp: socket"));
  UdpSocket socket(fd);
  const int on = 1;
  if (options.reuse_address && ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof on) != 0) {
    return IoError(Errno("udp: SO_REUSEADDR"));
  }
  if (options.receive_buffer_bytes > 0) {
    // The kernel caps this at net.core.rmem_max without complaint; receive_buffer_bytes() tells.
    ::setsockopt(
        fd, SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes, sizeof options.receive_buffer_bytes);
  }
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(port);
  address.sin_addr = *local;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    return IoError(Errno("udp: bind " + local_ip + ":" + std::to_string(port)));
  }
  return socket;
}

UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

Status UdpSocket::JoinMulticast(const std::string& group, const std::string& interface_ip) {
  auto group_address = ResolveIpv4(group);
  if (!group_address.ok()) return group_address.status();
  if (!IsMulticast(*group_address)) return InvalidArgument("udp: " + group + " is not a multicast group");
  auto interface_address = ResolveIpv4(interface_ip);
  if (!interface_address.ok()) return interface_address.status();
  ip_mreq request{};
  request.imr_multiaddr = *group_address;
  request.imr_interface = *interface_address;
  if (::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &request, sizeof request) != 0) {
    return IoError(Errno("udp: joining multicast group " + group + " on interface " + interface_ip));
  }
  return Status::Ok();
}

Status UdpSocket::SetMulticastInterface(const std::string& interface_ip) {
  auto interface_address = ResolveIpv4(interface_ip);
  if (!interface_address.ok()) return interface_address.status();
  if (::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &*interface_address, sizeof(in_addr)) != 0) {
    return IoError(Errno("udp: multicast interface " + interface_ip));
  }
  return Status::Ok();
}

Result<size_t> UdpSocket::Receive(std::span<uint8_t> buffer,
                                  int timeout_ms,
                                  sockaddr_in* from,
                                  bool* truncated) {
  pollfd waiting{fd_, POLLIN, 0};
  const int ready = ::poll(&waiting, 1, timeout_ms);
  if (ready == 0 || (ready < 0 && errno == EINTR)) return size_t{0};
  if (ready < 0) return IoError(Errno("udp: poll"));
  sockaddr_in sender{};
  socklen_t sender_length = sizeof sender;
  // MSG_TRUNC makes recvfrom report the datagram's full length even when it did not fit.
  const ssize_t n = ::recvfrom(fd_,
                               buffer.data(),
                               buffer.size(),
                               MSG_TRUNC | MSG_DONTWAIT,
                               reinterpret_cast<sockaddr*>(&sender),
                               &sender_length);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return size_t{0};
    return IoError(Errno("udp: recvfrom"));
  }
  if (from != nullptr) *from = sender;
  if (truncated != nullptr) *truncated = size_t(n) > buffer.size();
  return std::min(size_t(n), buffer.size());
}

Status UdpSocket::SendTo(std::span<const uint8_t> datagram, const sockaddr_in& to) {
  const ssize_t n =
      ::sendto(fd_, datagram.data(), datagram.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  if (n < 0) return IoError(Errno("udp: send to " + AddressToString(to)));
  return Status::Ok();
}

Status UdpSocket::Connect(const sockaddr_in& to) {
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&to), sizeof to) != 0) {
    return IoError(Errno("udp: connect to " + AddressToString(to)));
  }
  return Status::Ok();
}

int UdpSocket::TrySend(std::span<const uint8_t> datagram) {
  return ::send(fd_, datagram.data(), datagram.size(), MSG_DONTWAIT) < 0 ? errno : 0;
}

uint16_t UdpSocket::local_port() const {
  sockaddr_in address{};
  socklen_t length = sizeof address;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) return 0;
  return ntohs(address.sin_port);
}

int UdpSocket::receive_buffer_bytes() const {
  int bytes = 0;
  socklen_t length = sizeof bytes;
  ::getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &bytes, &length);
  return bytes;
}

}  // namespace mimic::capture
