#include "mimic/capture/natnet_server.h"

#include <algorithm>
#include <cstring>

#include "mimic/capture/replay_source.h"

namespace mimic::capture {
namespace {

constexpr size_t kMaxDatagram = 65536;

bool SameAddress(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

}  // namespace

Status NatNetServerOptions::Validate() const {
  if (destination.port == 0) return InvalidArgument("natnet server: the destination port must not be 0");
  if (!(client_timeout_s > 0.0)) return InvalidArgument("natnet server: client_timeout_s must be > 0");
  if (!version.AtLeast(2, 0) || version.major > 4) {
    return Unsupported("natnet server: bitstream " + version.ToString() + " (2.0 to 4.x are sent)");
  }
  return Status::Ok();
}

NatNetServer::~NatNetServer() = default;

Result<std::unique_ptr<NatNetServer>> NatNetServer::Open(const NatNetServerOptions& options,
                                                         natnet::ModelDefinitions models) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<NatNetServer> server(new NatNetServer());
  server->options_ = options;
  server->models_ = std::move(models);
  server->version_ = options.version;
  const uint16_t port =
      options.serve_commands
          ? (options.command_port != 0 ? options.command_port : uint16_t(options.destination.port - 1))
          : uint16_t(0);
  UdpSocketOptions socket_options;
  socket_options.receive_buffer_bytes = 1 << 20;
  auto socket = UdpSocket::Bind(options.local_ip, port, socket_options);
  if (!socket.ok()) return socket.status();
  server->socket_ = std::move(socket.value());
  auto destination = ResolveEndpoint(options.destination);
  if (!destination.ok()) return destination.status();
  server->destination_ = *destination;
  if (IsMulticast(destination->sin_addr) && options.local_ip != "0.0.0.0") {
    MIMIC_RETURN_IF_ERROR(server->socket_->SetMulticastInterface(options.local_ip));
  }
  server->in_.resize(kMaxDatagram);
  return server;
}

uint16_t NatNetServer::command_port() const { return socket_->local_port(); }

void NatNetServer::ServeCommands() {
  if (!options_.serve_commands) return;
  sockaddr_in from{};
  while (true) {
    in_.resize(kMaxDatagram);
    auto n = socket_->Receive(in_, 0, &from);
    if (!n.ok() || *n == 0) break;
    Answer(std::span(in_).first(*n), from);
  }
  const int64_t now = SteadyNowNs();
  std::erase_if(clients_, [&](const Client& c) {
    return now - c.last_heard_ns > int64_t(options_.client_timeout_s * 1e9);
  });
  counters_.unicast_clients = int64_t(clients_.size());
}

void NatNetServer::Answer(std::span<const uint8_t> datagram, const sockaddr_in& from) {
  auto header = natnet::DecodeHeader(datagram);
  if (!header.ok()) return;  // not ours to diagnose: a client sent garbage
  ++counters_.commands;
  const std::span<const uint8_t> payload = datagram.subspan(4, header->payload_bytes);
  switch (header->id) {
    case natnet::MessageId::kConnect: {
      natnet::ServerInfo info;
      info.application = options_.application;
      info.natnet_version = version_;
      info.clock_frequency_hz = kClockFrequencyHz;
      info.data_port = options_.destination.port;
      info.multicast = IsMulticast(destination_.sin_addr);
      std::memcpy(info.multicast_group.data(), &destination_.sin_addr, 4);
      if (natnet::EncodeServerInfo(info, &out_).ok()) (void)socket_->SendTo(out_, from);
      break;
    }
    case natnet::MessageId::kRequestModelDef:
      if (natnet::EncodeModelDefinitions(models_, version_, &out_).ok()) (void)socket_->SendTo(out_, from);
      break;
    case natnet::MessageId::kKeepAlive: {
      auto known = std::find_if(
          clients_.begin(), clients_.end(), [&](const Client& c) { return SameAddress(c.address, from); });
      if (known == clients_.end()) {
        clients_.push_back({from, SteadyNowNs()});
      } else {
        known->last_heard_ns = SteadyNowNs();
      }
      break;
    }
    case natnet::MessageId::kRequest: {
      const std::string text(reinterpret_cast<const char*>(payload.data()),
                             strnlen(reinterpret_cast<const char*>(payload.data()), payload.size()));
      std::string reply = "Unrecognized request";
      if (text.starts_with("Bitstream,")) {
        auto requested = natnet::ParseVersion(text.substr(10));
        if (requested.ok()) {
          version_ = *requested;
          reply = "OK";
        }
      }
      natnet::EncodeStringMessage(natnet::MessageId::kResponse, reply, &out_);
      (void)socket_->SendTo(out_, from);
      break;
    }
    case natnet::MessageId::kEchoRequest: {
      // The client's stamp comes back with ours: enough for it to estimate the clock offset.
      std::vector<uint8_t> echo(payload.begin(), payload.end());
      const uint64_t now = uint64_t(SteadyNowNs());
      for (int i = 0; i < 8; ++i) echo.push_back(uint8_t(now >> (8 * i)));
      natnet::EncodeMessage(natnet::MessageId::kEchoResponse, echo, &out_);
      (void)socket_->SendTo(out_, from);
      break;
    }
    default: break;
  }
}

Status NatNetServer::Send(natnet::FrameOfData* frame) {
  ServeCommands();
  frame->transmit_ticks = uint64_t(SteadyNowNs());
  MIMIC_RETURN_IF_ERROR(natnet::EncodeFrameOfData(*frame, version_, &out_));
  Status status = socket_->SendTo(out_, destination_);
  for (const Client& client : clients_) {
    Status sent = socket_->SendTo(out_, client.address);
    if (status.ok()) status = std::move(sent);
  }
  if (!status.ok()) {
    ++counters_.send_errors;
    return status;
  }
  ++counters_.frames_sent;
  return Status::Ok();
}

}  // namespace mimic::capture
