// A NatNet client over UDP: receives frames from a Motive-like server by multicast (joined on a
// chosen interface) or unicast (connected on the command port and kept alive), learns the
// server's bitstream version from its server info, and says what to check when nothing arrives.
// It hands every datagram out exactly as received, so a recorder can keep the raw stream.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mimic/capture/natnet.h"
#include "mimic/capture/udp.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct NatNetClientOptions {
  // The server: its address and data port ("udp://192.168.0.106:1511"). Frames are received on
  // this port on `interface_ip`; commands go to the server's command port.
  UdpEndpoint server{"127.0.0.1", 1511};
  uint16_t command_port = 0;    // 0: the data port - 1, as Motive's 1510 / 1511
  std::string multicast_group;  // join this group (e.g. 239.255.42.99) on `interface_ip`
  std::string interface_ip = "0.0.0.0";
  // Ask the server to send frames to this client (connect, then keep-alive), for networks that
  // block multicast. Frames then arrive on the command socket.
  bool unicast = false;
  // The bitstream to decode (and, in unicast, to ask the server for). Unset: the server's own,
  // from its server info; 3.0 until that arrives.
  std::optional<natnet::Version> version;
  double connect_retry_s = 1.0;  // connect again this often until the server answers
  double keep_alive_s = 1.0;     // unicast keep-alive interval
  UdpSocketOptions socket;

  Status Validate() const;
  uint16_t resolved_command_port() const {
    return command_port != 0 ? command_port : uint16_t(server.port - 1);
  }
};

// One datagram as it came off the wire.
struct NatNetDatagram {
  std::vector<uint8_t> bytes;  // the whole datagram, header included
  int64_t arrival_ns = 0;      // steady clock
  sockaddr_in sender{};
  bool on_command_socket = false;
  bool truncated = false;  // longer than the receive buffer (64 KiB, a NatNet datagram's limit)
};

struct NatNetClientCounters {
  int64_t datagrams = 0;
  int64_t bytes = 0;
  int64_t frames = 0;
  int64_t decode_errors = 0;  // malformed or truncated frames and messages, skipped
  int64_t server_infos = 0;
  int64_t model_definitions = 0;
  int64_t other_messages = 0;
  int64_t connects_sent = 0;
  int64_t keep_alives_sent = 0;
};

class NatNetClient {
 public:
  enum class Kind { kNone, kFrame, kServerInfo, kModelDefinitions, kOther, kError };

  // Binds the data socket (and joins the group) and the command socket; sends the first connect.
  static Result<std::unique_ptr<NatNetClient>> Open(const NatNetClientOptions& options);
  ~NatNetClient();

  // Waits up to `timeout_ms` for a datagram on either socket, sending connects and keep-alives as
  // they fall due. Returns false when nothing came. `out` reuses its storage.
  Result<bool> Receive(NatNetDatagram* out, int timeout_ms);

  // What a datagram is. Server info and model definitions update the client; a frame of data is
  // decoded into `frame` (storage reused). A malformed datagram is kError with the reason in
  // `error`, counted, and the stream goes on.
  Kind Handle(const NatNetDatagram& datagram, natnet::FrameOfData* frame, Status* error);

  const std::optional<natnet::ServerInfo>& server_info() const { return server_info_; }
  const natnet::ModelDefinitions& model_definitions() const { return models_; }
  natnet::Version version() const;
  bool version_confirmed() const;  // by the server's info or the user's choice
  const NatNetClientCounters& counters() const { return counters_; }
  const NatNetClientOptions& options() const { return options_; }
  const std::optional<sockaddr_in>& last_sender() const { return last_sender_; }

  // "data on 0.0.0.0:1511, multicast 239.255.42.99 on 10.0.0.2, commands to 192.168.0.106:1510"
  std::string Describe() const;
  // When no frame has come for a while: what was tried and what to check, one line each.
  std::vector<std::string> Diagnose(double seconds_without_frames) const;

 private:
  explicit NatNetClient(const NatNetClientOptions& options);
  void SendCommands(int64_t now_ns);

  NatNetClientOptions options_;
  std::optional<UdpSocket> data_socket_;
  std::optional<UdpSocket> command_socket_;
  sockaddr_in command_address_{};
  std::optional<natnet::ServerInfo> server_info_;
  natnet::ModelDefinitions models_;
  NatNetClientCounters counters_;
  std::optional<sockaddr_in> last_sender_;
  int64_t last_connect_ns_ = 0;
  int64_t last_keep_alive_ns_ = 0;
  bool models_requested_ = false;
  std::vector<uint8_t> scratch_;         // commands being sent
  std::vector<uint8_t> receive_buffer_;  // a datagram's largest size
};

}  // namespace mimic::capture
