// A small pcapng reader for tests: the UDP datagrams of a capture, from Enhanced Packet Blocks over
// Ethernet, IPv4 and UDP. Other blocks, link types and protocols are skipped; IPv4 fragments are
// Unsupported. Errors name the file and the byte offset of what is wrong.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::testing {

struct UdpDatagram {
  int64_t timestamp_ns = 0;  // since 1970, with the interface's resolution and offset applied
  std::array<uint8_t, 4> source_ip{}, destination_ip{};
  uint16_t source_port = 0, destination_port = 0;
  std::vector<uint8_t> payload;
};

namespace pcapng_internal {

inline constexpr uint32_t kSectionHeader = 0x0A0D0D0A;
inline constexpr uint32_t kInterfaceDescription = 1;
inline constexpr uint32_t kEnhancedPacket = 6;
inline constexpr uint32_t kByteOrderMagic = 0x1A2B3C4D;
inline constexpr uint16_t kLinkTypeEthernet = 1;

inline uint16_t BigU16(const uint8_t* p) { return uint16_t(p[0] << 8 | p[1]); }

struct Interface {
  uint16_t link_type = 0;
  // Timestamps count units of 10^-exponent s, or of 2^-exponent s when binary.
  int exponent = 6;
  bool binary = false;
  int64_t offset_s = 0;

  int64_t ToNs(uint64_t ticks) const {
    if (binary) {
      const uint64_t seconds = ticks >> exponent;
      const uint64_t fraction = ticks - (seconds << exponent);
      return int64_t(seconds) * 1000000000 + int64_t(std::ldexp(double(fraction), -exponent) * 1e9) +
             offset_s * 1000000000;
    }
    int64_t ns = int64_t(ticks);
    for (int e = exponent; e < 9; ++e) ns *= 10;
    for (int e = exponent; e > 9; --e) ns /= 10;
    return ns + offset_s * 1000000000;
  }
};

class Reader {
 public:
  Reader(std::span<const uint8_t> file, std::string name) : file_(file), name_(std::move(name)) {}

  Result<std::vector<UdpDatagram>> Read() {
    std::vector<UdpDatagram> datagrams;
    size_t at = 0;
    while (at < file_.size()) {
      if (file_.size() - at < 12) return Error(at, "block header cut short: " + Left(at));
      const uint32_t type = Word(at);
      if (type == kSectionHeader) {
        if (file_.size() - at < 28) return Error(at, "section header cut short: " + Left(at));
        const uint32_t magic = uint32_t(file_[at + 8]) | uint32_t(file_[at + 9]) << 8 |
                               uint32_t(file_[at + 10]) << 16 | uint32_t(file_[at + 11]) << 24;
        if (magic != kByteOrderMagic && magic != Swap(kByteOrderMagic)) {
          return Error(at + 8, "byte-order magic is not 0x1A2B3C4D: not a pcapng file");
        }
        big_endian_ = magic != kByteOrderMagic;
        interfaces_.clear();
      } else if (at == 0) {
        return Error(0, "no section header block: not a pcapng file");
      }
      const uint32_t length = Word(at + 4);
      if (length < 12 || length % 4 != 0 || length > file_.size() - at) {
        return Error(at + 4,
                     "block length " + std::to_string(length) +
                         " is not a multiple of 4 of at least 12 within the " + Left(at));
      }
      if (Word(at + length - 4) != length)
        return Error(at + length - 4, "trailing block length differs from the leading one");
      const std::span<const uint8_t> body = file_.subspan(at + 8, length - 12);
      if (type == kInterfaceDescription) {
        MIMIC_RETURN_IF_ERROR(ReadInterface(at, body));
      } else if (type == kEnhancedPacket) {
        MIMIC_RETURN_IF_ERROR(ReadPacket(at, body, &datagrams));
      }
      at += length;
    }
    return datagrams;
  }

 private:
  static uint32_t Swap(uint32_t v) { return v >> 24 | (v >> 8 & 0xff00) | (v << 8 & 0xff0000) | v << 24; }

  uint32_t Word(size_t at) const {
    const uint8_t* p = file_.data() + at;
    const uint32_t le = uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
    return big_endian_ ? Swap(le) : le;
  }
  uint16_t Half(size_t at) const {
    const uint8_t* p = file_.data() + at;
    return big_endian_ ? BigU16(p) : uint16_t(p[0] | p[1] << 8);
  }
  std::string Left(size_t at) const { return std::to_string(file_.size() - at) + " bytes left"; }

  Status Error(size_t at, const std::string& what) const {
    return DataLoss(name_ + ": byte " + std::to_string(at) + ": " + what);
  }

  Status ReadInterface(size_t block, std::span<const uint8_t> body) {
    if (body.size() < 8)
      return Error(block + 8, "interface description needs 8 bytes, has " + std::to_string(body.size()));
    const size_t base = block + 8;
    Interface iface;
    iface.link_type = Half(base);
    for (size_t at = 8; at + 4 <= body.size();) {
      const uint16_t code = Half(base + at), length = Half(base + at + 2);
      if (code == 0) break;  // end of options
      if (length > body.size() - at - 4) return Error(base + at, "option overruns its block");
      if (code == 9 && length >= 1) {  // if_tsresol
        const uint8_t resolution = body[at + 4];
        iface.binary = (resolution & 0x80) != 0;
        iface.exponent = resolution & 0x7f;
        if (iface.exponent > (iface.binary ? 63 : 18)) {
          return Error(base + at + 4,
                       "timestamp resolution " + std::to_string(resolution) + " is out of range");
        }
      } else if (code == 14 && length >= 8) {  // if_tsoffset
        const uint64_t first = Word(base + at + 4), second = Word(base + at + 8);
        iface.offset_s = int64_t(big_endian_ ? first << 32 | second : second << 32 | first);
      }
      at += 4 + (size_t(length) + 3) / 4 * 4;
    }
    interfaces_.push_back(iface);
    return Status::Ok();
  }

  Status ReadPacket(size_t block, std::span<const uint8_t> body, std::vector<UdpDatagram>* out) const {
    const size_t base = block + 8;
    if (body.size() < 20)
      return Error(base, "enhanced packet block needs 20 bytes, has " + std::to_string(body.size()));
    const uint32_t interface_id = Word(base);
    if (interface_id >= interfaces_.size()) {
      return Error(base, "interface " + std::to_string(interface_id) + " was not described");
    }
    const Interface& iface = interfaces_[interface_id];
    const uint64_t ticks = uint64_t(Word(base + 4)) << 32 | Word(base + 8);
    const uint32_t captured = Word(base + 12);
    if (captured > body.size() - 20)
      return Error(base + 12, "captured length " + std::to_string(captured) + " overruns its block");
    if (iface.link_type != kLinkTypeEthernet) return Status::Ok();
    const std::span<const uint8_t> frame = body.subspan(20, captured);
    const size_t frame_at = base + 20;

    size_t ip = 14;
    if (frame.size() < ip) return Error(frame_at, "Ethernet header cut short");
    uint16_t ether_type = BigU16(&frame[12]);
    if (ether_type == 0x8100) {  // one VLAN tag
      if (frame.size() < 18) return Error(frame_at, "VLAN tag cut short");
      ether_type = BigU16(&frame[16]);
      ip = 18;
    }
    if (ether_type != 0x0800) return Status::Ok();
    if (frame.size() < ip + 20) return Error(frame_at + ip, "IPv4 header cut short");
    const size_t header_bytes = size_t(frame[ip] & 0x0f) * 4;
    const size_t total_bytes = BigU16(&frame[ip + 2]);
    if ((frame[ip] >> 4) != 4 || header_bytes < 20 || total_bytes < header_bytes ||
        ip + total_bytes > frame.size()) {
      return Error(frame_at + ip, "IPv4 header is malformed or the packet was cut by the capture");
    }
    if (frame[ip + 9] != 17) return Status::Ok();  // not UDP
    if ((BigU16(&frame[ip + 6]) & 0x3fff) != 0)
      return Unsupported(name_ + ": byte " + std::to_string(frame_at + ip) + ": IPv4 fragment");
    const size_t udp = ip + header_bytes;
    if (total_bytes - header_bytes < 8) return Error(frame_at + udp, "UDP header cut short");
    const size_t udp_bytes = BigU16(&frame[udp + 4]);
    if (udp_bytes < 8 || udp_bytes > total_bytes - header_bytes) {
      return Error(frame_at + udp + 4,
                   "UDP length " + std::to_string(udp_bytes) + " does not fit its IPv4 packet");
    }
    UdpDatagram& datagram = out->emplace_back();
    datagram.timestamp_ns = iface.ToNs(ticks);
    std::copy_n(&frame[ip + 12], 4, datagram.source_ip.begin());
    std::copy_n(&frame[ip + 16], 4, datagram.destination_ip.begin());
    datagram.source_port = BigU16(&frame[udp]);
    datagram.destination_port = BigU16(&frame[udp + 2]);
    // The UDP length, not the frame's: Ethernet pads short frames to 60 bytes.
    datagram.payload.assign(frame.begin() + long(udp + 8), frame.begin() + long(udp + udp_bytes));
    return Status::Ok();
  }

  std::span<const uint8_t> file_;
  std::string name_;
  bool big_endian_ = false;
  std::vector<Interface> interfaces_;
};

}  // namespace pcapng_internal

// `name` is what errors call the bytes.
inline Result<std::vector<UdpDatagram>> ReadPcapngUdp(std::span<const uint8_t> file,
                                                      const std::string& name) {
  return pcapng_internal::Reader(file, name).Read();
}

inline Result<std::vector<UdpDatagram>> ReadPcapngUdpFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path.string() + ": cannot open");
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ReadPcapngUdp(bytes, path.string());
}

}  // namespace mimic::testing
