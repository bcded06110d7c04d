// A NatNet server over UDP: sends frames of data to a multicast group or a unicast address, and
// answers clients on its command port as Motive does (server info for a connect, model
// definitions, keep-alives, a unicast client's frames, the bitstream version a client asks for).
// `mimic replay` stands in for a capture system with it; `mimic live --restream` re-sends its
// labeled markers with it.
#pragma once

#include <netinet/in.h>

#include <memory>
#include <string>
#include <vector>

#include "mimic/capture/natnet.h"
#include "mimic/capture/udp.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct NatNetServerOptions {
  UdpEndpoint destination{"127.0.0.1", 1511};  // where frames go: a multicast group or an address
  // The command port clients connect to; 0: the destination port - 1. Bound on `local_ip`.
  uint16_t command_port = 0;
  std::string local_ip = "0.0.0.0";     // also the interface multicast leaves through, unless 0.0.0.0
  natnet::Version version{3, 0, 0, 0};  // until a unicast client asks for another
  std::string application = "mimic";
  // Unicast clients that send nothing (no keep-alive) for this long stop getting frames.
  double client_timeout_s = 5.0;
  bool serve_commands = true;

  Status Validate() const;
};

struct NatNetServerCounters {
  int64_t frames_sent = 0;
  int64_t send_errors = 0;
  int64_t commands = 0;
  int64_t unicast_clients = 0;  // now
};

class NatNetServer {
 public:
  static Result<std::unique_ptr<NatNetServer>> Open(const NatNetServerOptions& options,
                                                    natnet::ModelDefinitions models = {});
  ~NatNetServer();

  // Answers pending commands, then sends the frame to the destination and to every unicast
  // client, stamping its transmit time. A failed send is counted and returned; the next frame is
  // tried again.
  Status Send(natnet::FrameOfData* frame);
  // Answers pending commands without sending a frame (for a paused stream).
  void ServeCommands();

  const natnet::Version& version() const { return version_; }
  // Clock ticks the frames' timestamps count: nanoseconds of the steady clock.
  static constexpr uint64_t kClockFrequencyHz = 1'000'000'000;
  const NatNetServerCounters& counters() const { return counters_; }
  uint16_t command_port() const;

 private:
  NatNetServer() = default;
  void Answer(std::span<const uint8_t> datagram, const sockaddr_in& from);

  struct Client {
    sockaddr_in address{};
    int64_t last_heard_ns = 0;
  };
  NatNetServerOptions options_;
  natnet::ModelDefinitions models_;
  natnet::Version version_;
  std::optional<UdpSocket> socket_;  // sends frames, answers commands
  sockaddr_in destination_{};
  std::vector<Client> clients_;
  NatNetServerCounters counters_;
  std::vector<uint8_t> out_, in_;
};

}  // namespace mimic::capture
