// UDP sockets for the network sources and senders: IPv4, unicast and multicast on a chosen
// interface, waits bounded by a timeout so the threads that own them can stop promptly.
#pragma once

#include <netinet/in.h>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "mimic/core/status.h"

namespace mimic::capture {

// "udp://HOST:PORT" (HOST an IPv4 address or a name; "udp://" may be left out).
struct UdpEndpoint {
  std::string host;
  uint16_t port = 0;

  static Result<UdpEndpoint> Parse(std::string_view text);
  std::string ToString() const;  // "udp://HOST:PORT"
};

// The IPv4 address of a dotted quad or a host name; errors name the text.
Result<in_addr> ResolveIpv4(const std::string& host);
Result<sockaddr_in> ResolveEndpoint(const UdpEndpoint& endpoint);
std::string AddressToString(const sockaddr_in& address);  // "192.168.0.106:1511"
bool IsMulticast(const in_addr& address);

struct UdpSocketOptions {
  // Kernel receive buffer: a burst of a few hundred frames while a thread is descheduled must fit.
  int receive_buffer_bytes = 8 << 20;
  bool reuse_address = true;  // several listeners may share a multicast port, as with Motive

  Status Validate() const;
};

// One bound IPv4 UDP socket. Movable; closes on destruction. Not thread-safe, except that one
// thread may send while another receives.
class UdpSocket {
 public:
  // Binds to `local_ip`:`port` ("0.0.0.0" any interface; port 0 picks a free one).
  static Result<UdpSocket> Bind(const std::string& local_ip,
                                uint16_t port,
                                const UdpSocketOptions& options = {});
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  ~UdpSocket();

  // Joins `group` on the interface whose address is `interface_ip` ("0.0.0.0": the kernel's
  // choice, which on a machine with several networks is often the wrong one).
  Status JoinMulticast(const std::string& group, const std::string& interface_ip);
  // Multicast sends leave through this interface.
  Status SetMulticastInterface(const std::string& interface_ip);

  // Waits up to `timeout_ms` for one datagram. Returns its length, or 0 when none came in time. A
  // datagram longer than `buffer` is cut to fit and flagged in `truncated`.
  Result<size_t> Receive(std::span<uint8_t> buffer,
                         int timeout_ms,
                         sockaddr_in* from,
                         bool* truncated = nullptr);
  Status SendTo(std::span<const uint8_t> datagram, const sockaddr_in& to);

  // Sends to `to` only from then on, so that the kernel reports what ICMP says of it (a closed
  // port as ECONNREFUSED on a later send), which an unconnected socket never hears.
  Status Connect(const sockaddr_in& to);
  // One datagram to the connected address, without waiting and without formatting anything, for a
  // sender that must not block and counts its failures: 0, or the errno (EAGAIN: buffer full).
  int TrySend(std::span<const uint8_t> datagram);

  uint16_t local_port() const;
  int receive_buffer_bytes() const;  // what the kernel granted
  int fd() const { return fd_; }

 private:
  explicit UdpSocket(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace mimic::capture
