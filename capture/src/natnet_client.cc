#include "mimic/capture/natnet_client.h"

#include <arpa/inet.h>
#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "mimic/capture/replay_source.h"

namespace mimic::capture {
namespace {

constexpr size_t kMaxDatagram = 65536;

// A connect carries the client's sSender block: application name (256 bytes), its version and
// the NatNet version it speaks (4 bytes each).
std::vector<uint8_t> ConnectPayload(const std::optional<natnet::Version>& version) {
  std::vector<uint8_t> payload(264, 0);
  std::memcpy(payload.data(), "mimic", 5);
  if (version) {
    payload[260] = version->major;
    payload[261] = version->minor;
  }
  return payload;
}

}  // namespace

Status NatNetClientOptions::Validate() const {
  if (server.port == 0) return InvalidArgument("natnet: the server's data port must not be 0");
  if (command_port == 0 && server.port < 2) return InvalidArgument("natnet: give the command port");
  if (!(connect_retry_s > 0.0) || !(keep_alive_s > 0.0)) {
    return InvalidArgument("natnet: connect_retry_s and keep_alive_s must be > 0");
  }
  return socket.Validate();
}

NatNetClient::NatNetClient(const NatNetClientOptions& options) : options_(options) {}
NatNetClient::~NatNetClient() = default;

Result<std::unique_ptr<NatNetClient>> NatNetClient::Open(const NatNetClientOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<NatNetClient> client(new NatNetClient(options));
  // Multicast frames reach a socket bound to the group's port on any address; binding the
  // interface's own address would filter them out.
  const std::string bind_ip = options.multicast_group.empty() ? options.interface_ip : "0.0.0.0";
  if (!options.unicast) {
    auto data = UdpSocket::Bind(bind_ip, options.server.port, options.socket);
    if (!data.ok()) return data.status();
    client->data_socket_ = std::move(data.value());
    if (!options.multicast_group.empty()) {
      MIMIC_RETURN_IF_ERROR(
          client->data_socket_->JoinMulticast(options.multicast_group, options.interface_ip));
    }
  }
  auto command = UdpSocket::Bind(options.interface_ip, 0, options.socket);
  if (!command.ok()) return command.status();
  client->command_socket_ = std::move(command.value());
  auto command_address = ResolveEndpoint({options.server.host, options.resolved_command_port()});
  if (!command_address.ok()) return command_address.status();
  client->command_address_ = *command_address;
  client->receive_buffer_.resize(kMaxDatagram);
  client->SendCommands(SteadyNowNs());
  return client;
}

natnet::Version NatNetClient::version() const {
  if (options_.version) return *options_.version;
  if (server_info_) return server_info_->natnet_version;
  return natnet::Version{3, 0, 0, 0};
}

bool NatNetClient::version_confirmed() const {
  return options_.version.has_value() || server_info_.has_value();
}

void NatNetClient::SendCommands(int64_t now_ns) {
  // A send that fails (no route yet, the server not up) is retried at the next interval; the
  // diagnosis reports the silence that follows.
  std::vector<uint8_t>& out = scratch_;
  if (!server_info_ && now_ns - last_connect_ns_ >= int64_t(options_.connect_retry_s * 1e9)) {
    natnet::EncodeMessage(natnet::MessageId::kConnect, ConnectPayload(options_.version), &out);
    (void)command_socket_->SendTo(out, command_address_);
    if (options_.version && options_.unicast) {
      natnet::EncodeStringMessage(natnet::MessageId::kRequest,
                                  "Bitstream," + std::to_string(options_.version->major) + "." +
                                      std::to_string(options_.version->minor),
                                  &out);
      (void)command_socket_->SendTo(out, command_address_);
    }
    last_connect_ns_ = now_ns;
    ++counters_.connects_sent;
  }
  if (server_info_ && !models_requested_) {
    natnet::EncodeMessage(natnet::MessageId::kRequestModelDef, {}, &out);
    (void)command_socket_->SendTo(out, command_address_);
    models_requested_ = true;
  }
  if (options_.unicast && server_info_ &&
      now_ns - last_keep_alive_ns_ >= int64_t(options_.keep_alive_s * 1e9)) {
    natnet::EncodeMessage(natnet::MessageId::kKeepAlive, {}, &out);
    (void)command_socket_->SendTo(out, command_address_);
    last_keep_alive_ns_ = now_ns;
    ++counters_.keep_alives_sent;
  }
}

Result<bool> NatNetClient::Receive(NatNetDatagram* out, int timeout_ms) {
  SendCommands(SteadyNowNs());
  pollfd fds[2];
  int count = 0;
  if (data_socket_) fds[count++] = {data_socket_->fd(), POLLIN, 0};
  fds[count++] = {command_socket_->fd(), POLLIN, 0};
  // Wake at least at the next keep-alive or connect retry.
  const int ready = ::poll(fds, nfds_t(count), std::min(timeout_ms, 250));
  if (ready < 0 && errno != EINTR) return IoError(std::string("natnet: poll: ") + std::strerror(errno));
  if (ready <= 0) return false;
  UdpSocket* socket = nullptr;
  if (data_socket_ && (fds[0].revents & POLLIN)) {
    socket = &*data_socket_;
  } else {
    socket = &*command_socket_;
  }
  // Into the fixed buffer, then only the datagram's bytes copied: resizing `out` to 64 KiB first
  // would zero-fill it every time.
  auto n = socket->Receive(receive_buffer_, 0, &out->sender, &out->truncated);
  if (!n.ok()) return n.status();
  if (*n == 0) return false;
  out->bytes.assign(receive_buffer_.begin(), receive_buffer_.begin() + long(*n));
  out->arrival_ns = SteadyNowNs();
  out->on_command_socket = socket == &*command_socket_;
  ++counters_.datagrams;
  counters_.bytes += int64_t(*n);
  last_sender_ = out->sender;
  return true;
}

NatNetClient::Kind NatNetClient::Handle(const NatNetDatagram& datagram,
                                        natnet::FrameOfData* frame,
                                        Status* error) {
  auto fail = [&](Status status) {
    ++counters_.decode_errors;
    if (error != nullptr) *error = std::move(status);
    return Kind::kError;
  };
  if (datagram.truncated) {
    return fail(DataLoss("natnet: a datagram from " + AddressToString(datagram.sender) + " was longer than " +
                         std::to_string(kMaxDatagram) + " bytes"));
  }
  auto header = natnet::DecodeHeader(datagram.bytes);
  if (!header.ok()) return fail(header.status());
  const std::span<const uint8_t> payload = std::span(datagram.bytes).subspan(4, header->payload_bytes);
  switch (header->id) {
    case natnet::MessageId::kFrameOfData: {
      Status status = natnet::DecodeFrameOfData(payload, version(), frame);
      if (!status.ok()) return fail(std::move(status));
      ++counters_.frames;
      return Kind::kFrame;
    }
    case natnet::MessageId::kServerInfo: {
      natnet::ServerInfo info;
      Status status = natnet::DecodeServerInfo(payload, &info);
      if (!status.ok()) return fail(std::move(status));
      server_info_ = std::move(info);
      ++counters_.server_infos;
      return Kind::kServerInfo;
    }
    case natnet::MessageId::kModelDef: {
      Status status = natnet::DecodeModelDefinitions(payload, version(), &models_);
      if (!status.ok()) return fail(std::move(status));
      ++counters_.model_definitions;
      return Kind::kModelDefinitions;
    }
    default: ++counters_.other_messages; return Kind::kOther;
  }
}

std::string NatNetClient::Describe() const {
  std::string text;
  if (data_socket_) {
    text = "data on " + (options_.multicast_group.empty() ? options_.interface_ip : std::string("0.0.0.0")) +
           ":" + std::to_string(data_socket_->local_port());
    if (!options_.multicast_group.empty()) {
      text += ", multicast " + options_.multicast_group + " on " + options_.interface_ip;
    }
  } else {
    text = "unicast: data on the command socket, port " + std::to_string(command_socket_->local_port());
  }
  text += ", commands to " + AddressToString(command_address_);
  return text;
}

std::vector<std::string> NatNetClient::Diagnose(double seconds_without_frames) const {
  std::vector<std::string> lines;
  char head[160];
  std::snprintf(head, sizeof head, "no frames for %.1f s (%s)", seconds_without_frames, Describe().c_str());
  lines.push_back(head);
  if (counters_.datagrams == 0) {
    lines.push_back(
        "nothing at all has arrived: is the server streaming, to this machine's address or group?");
    if (!options_.multicast_group.empty() && options_.interface_ip == "0.0.0.0") {
      lines.push_back(
          "multicast joined on the kernel's default interface: give --interface with the address of the "
          "network the capture system is on");
    } else if (options_.multicast_group.empty() && !options_.unicast) {
      lines.push_back(
          "no multicast group joined: if the server multicasts (Motive's default 239.255.42.99), give "
          "--multicast GROUP --interface IP");
    }
    lines.push_back(
        "check the subnet (this machine and the server on the same one), a firewall dropping UDP " +
        std::to_string(options_.server.port) + " and " + std::to_string(options_.resolved_command_port()) +
        ", and that the server's data port is " + std::to_string(options_.server.port));
    if (!options_.unicast) lines.push_back("networks that block multicast need unicast (--unicast)");
  } else if (counters_.frames == 0) {
    lines.push_back(
        std::to_string(counters_.datagrams) + " datagrams arrived but no frame of data decoded (" +
        std::to_string(counters_.decode_errors) + " errors): bitstream version " + version().ToString() +
        (version_confirmed() ? "" : " assumed, the server has not answered the connect") +
        "; try --natnet-version");
  } else {
    lines.push_back(
        "frames were arriving and stopped: the server paused, restarted or the network went down");
  }
  if (!server_info_) {
    lines.push_back("the server has not answered " + std::to_string(counters_.connects_sent) +
                    " connect requests to " + AddressToString(command_address_));
  }
  return lines;
}

}  // namespace mimic::capture
