#include "mimic/capture/osc.h"

#include <bit>
#include <cassert>
#include <cstring>
#include <string>

namespace mimic::capture::osc {
namespace {

constexpr char kBundleTag[8] = "#bundle";  // seven characters and the NUL
constexpr size_t kTopLevel = ~size_t{0};   // an element outside a bundle has no byte count

uint32_t LoadUint32(const uint8_t* p) {
  return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]);
}

void StoreUint32(uint8_t* p, uint32_t bits) {
  p[0] = uint8_t(bits >> 24);
  p[1] = uint8_t(bits >> 16);
  p[2] = uint8_t(bits >> 8);
  p[3] = uint8_t(bits);
}

void AppendUint32(std::vector<uint8_t>& out, uint32_t bits) {
  out.resize(out.size() + 4);
  StoreUint32(out.data() + out.size() - 4, bits);
}

std::string_view UpToNul(std::string_view text) { return text.substr(0, text.find('\0')); }

// Bytes of an OSC-string of `length` characters: they, a NUL, then NULs to a multiple of 4.
size_t PaddedBytes(size_t length) { return (length / 4 + 1) * 4; }

void AppendString(std::vector<uint8_t>& out, std::string_view text) {
  text = UpToNul(text);
  const size_t at = out.size();
  out.insert(out.end(), text.begin(), text.end());
  out.resize(at + PaddedBytes(text.size()));
}

// An address quoted in an error: cut short, and what a terminal would not show replaced.
std::string Printable(std::string_view text) {
  constexpr size_t kMaxChars = 64;
  std::string out(text.substr(0, kMaxChars));
  for (char& c : out) {
    if (c < 0x20 || c > 0x7e) c = '?';
  }
  if (text.size() > kMaxChars) out += "...";
  return out;
}

// Bounds-checked decoding of one packet. Offsets are from the packet's start. Every element starts
// and ends on a multiple of 4 (the packet's length and every element's byte count are checked to
// be), so a string whose NUL is inside an element has its padding inside it too. The error text is
// built only on failure.
class Decoder {
 public:
  Decoder(std::span<const uint8_t> packet, std::vector<Message>* out)
      : data_(packet.data()), size_(packet.size()), out_(*out) {}

  Status Decode() {
    const bool ok = Packet();
    out_.resize(used_);
    return ok ? Status::Ok() : error_;
  }

 private:
  bool Packet() {
    if (size_ == 0) return Fail(0, nullptr, "the packet is empty");
    if (size_ % 4 != 0) {
      return Fail(0, nullptr, "the packet's " + std::to_string(size_) + " bytes are not a multiple of 4");
    }
    return Element(0, size_, kImmediately, 0);
  }

  bool Element(size_t begin, size_t end, uint64_t time_tag, int depth) {
    if (data_[begin] == '#') return Bundle(begin, end, depth);
    if (data_[begin] == '/') return MessageAt(begin, end, time_tag);
    return Fail(begin, nullptr, "neither a message (which starts with '/') nor a bundle ('#bundle')");
  }

  bool Bundle(size_t begin, size_t end, int depth) {
    constexpr size_t kHeaderBytes = sizeof kBundleTag + 8;
    if (end - begin < kHeaderBytes) {
      return Fail(begin, "bundle header", Needs(kHeaderBytes, end - begin));
    }
    if (std::memcmp(data_ + begin, kBundleTag, sizeof kBundleTag) != 0) {
      return Fail(begin, nullptr, "starts with '#' but not with \"#bundle\" and a NUL");
    }
    if (depth == kMaxBundleDepth) {
      return Fail(begin,
                  nullptr,
                  "bundles nested deeper than " + std::to_string(kMaxBundleDepth) + " are not decoded",
                  StatusCode::kUnsupported);
    }
    const uint64_t time_tag = uint64_t(LoadUint32(data_ + begin + 8)) << 32 | LoadUint32(data_ + begin + 12);
    size_t pos = begin + kHeaderBytes;
    for (int element = 0; pos < end; ++element) {
      path_[depth] = element;
      depth_ = depth + 1;
      const int32_t bytes = int32_t(LoadUint32(data_ + pos));  // 4 bytes are left: pos and end align
      const size_t left = end - pos - 4;
      if (bytes <= 0 || bytes % 4 != 0 || size_t(bytes) > left) {
        return Fail(pos,
                    "byte count",
                    std::to_string(bytes) + " is not a positive multiple of 4 up to the " +
                        std::to_string(left) + " bytes left in the bundle");
      }
      if (!Element(pos + 4, pos + 4 + size_t(bytes), time_tag, depth + 1)) return false;
      pos += 4 + size_t(bytes);
    }
    depth_ = depth;
    return true;
  }

  bool MessageAt(size_t begin, size_t end, uint64_t time_tag) {
    size_t pos = begin;
    std::string_view address, tags;
    if (!ReadString(&pos, end, "address", &address)) return false;
    address_ = address;
    in_message_ = true;
    // OSC 1.0 lets a decoder accept the messages of senders older than type tags, which end after
    // the address; but then a message cut after its address would decode, so they are refused.
    if (pos == end) return Fail(pos, "type tags", "missing (a message cut short, or from before OSC 1.0)");
    if (data_[pos] != ',') return Fail(pos, "type tags", "do not start with ','");
    if (!ReadString(&pos, end, "type tags", &tags)) return false;
    tags.remove_prefix(1);
    Message& message = FreeSlot();
    message.address = address;
    message.type_tags = tags;
    message.time_tag = time_tag;
    for (size_t i = 0; i < tags.size(); ++i) {
      argument_ = int(i) + 1;
      tag_ = tags[i];
      Argument value;
      if (!ReadArgument(&pos, end, &value)) return false;
      message.arguments.push_back(value);
    }
    argument_ = 0;
    if (pos != end) {
      return Fail(pos, nullptr, std::to_string(end - pos) + " bytes follow the last argument");
    }
    ++used_;  // only whole messages are kept
    in_message_ = false;
    return true;
  }

  bool ReadArgument(size_t* pos, size_t end, Argument* value) {
    switch (tag_) {
      case 'i':
      case 'f': {
        if (end - *pos < 4) return Fail(*pos, nullptr, Needs(4, end - *pos));
        const uint32_t bits = LoadUint32(data_ + *pos);
        *pos += 4;
        if (tag_ == 'i') {
          *value = int32_t(bits);
        } else {
          *value = std::bit_cast<float>(bits);
        }
        return true;
      }
      case 's': {
        std::string_view text;
        if (!ReadString(pos, end, nullptr, &text)) return false;
        *value = text;
        return true;
      }
      case 'b': {
        if (end - *pos < 4) return Fail(*pos, "blob size", Needs(4, end - *pos));
        const int32_t bytes = int32_t(LoadUint32(data_ + *pos));
        const size_t left = end - *pos - 4;
        if (bytes < 0 || size_t(bytes) > left) {
          return Fail(
              *pos,
              "blob size",
              std::to_string(bytes) + " runs past the message, " + std::to_string(left) + " bytes left");
        }
        const size_t data = *pos + 4, padded = (size_t(bytes) + 3) / 4 * 4;
        if (!ZeroPadding(data + size_t(bytes), data + padded, "blob")) return false;
        *value = Blob(data_ + data, size_t(bytes));
        *pos = data + padded;
        return true;
      }
      default:
        return Fail(
            *pos,
            nullptr,
            "type tag '" + Printable(std::string_view(&tag_, 1)) + "' is not decoded (only i, f, s and b)",
            StatusCode::kUnsupported);
    }
  }

  // An OSC-string at *pos: text, a NUL, NULs to a multiple of 4.
  bool ReadString(size_t* pos, size_t end, const char* field, std::string_view* text) {
    const void* nul = std::memchr(data_ + *pos, 0, end - *pos);
    if (nul == nullptr) {
      return Fail(*pos, field, "no NUL ends the string in the " + std::to_string(end - *pos) + " bytes left");
    }
    const size_t length = size_t(static_cast<const uint8_t*>(nul) - (data_ + *pos));
    const size_t padded_end = *pos + PaddedBytes(length);
    assert(padded_end <= end);
    if (!ZeroPadding(*pos + length + 1, padded_end, field)) return false;
    *text = std::string_view(reinterpret_cast<const char*>(data_ + *pos), length);
    *pos = padded_end;
    return true;
  }

  bool ZeroPadding(size_t begin, size_t end, const char* field) {
    for (size_t i = begin; i < end; ++i) {
      if (data_[i] != 0) return Fail(i, field, "padding byte is not NUL");
    }
    return true;
  }

  // The message after the ones decoded, keeping the storage of one decoded before.
  Message& FreeSlot() {
    if (used_ == out_.size()) out_.emplace_back();
    Message& message = out_[used_];
    message.arguments.clear();
    return message;
  }

  static std::string Needs(size_t bytes, size_t left) {
    return "needs " + std::to_string(bytes) + " bytes, " + std::to_string(left) + " left";
  }

  bool Fail(size_t at, const char* field, const std::string& what, StatusCode code = StatusCode::kDataLoss) {
    std::string text = "osc";
    for (int i = 0; i < depth_; ++i) text += ": bundle element " + std::to_string(path_[i] + 1);
    if (in_message_) text += ": message '" + Printable(address_) + "'";
    if (argument_ > 0) {
      text += ": argument " + std::to_string(argument_) + " '" + Printable(std::string_view(&tag_, 1)) + "'";
    }
    if (field != nullptr) text += std::string(": ") + field;
    error_ = Status(code, text + ": byte " + std::to_string(at) + ": " + what);
    return false;
  }

  const uint8_t* data_;
  size_t size_;
  std::vector<Message>& out_;
  size_t used_ = 0;
  // Where the decoder is, for the error text.
  int path_[kMaxBundleDepth] = {};  // element index within each enclosing bundle
  int depth_ = 0;
  bool in_message_ = false;
  std::string_view address_;
  int argument_ = 0;  // from 1, 0 outside the arguments
  char tag_ = 0;
  Status error_;
};

}  // namespace

size_t StringBytes(std::string_view text) { return PaddedBytes(UpToNul(text).size()); }

void StoreInt32(uint8_t* at, int32_t value) { StoreUint32(at, uint32_t(value)); }
void StoreFloat32(uint8_t* at, float value) { StoreUint32(at, std::bit_cast<uint32_t>(value)); }

void Writer::BeginElement() {
  if (open_elements_.empty()) {
    open_elements_.push_back(kTopLevel);
  } else {
    open_elements_.push_back(out_.size());
    out_.resize(out_.size() + 4);
  }
}

void Writer::EndElement() {
  assert(!open_elements_.empty() && "an End without its Begin");
  const size_t count_at = open_elements_.back();
  open_elements_.pop_back();
  if (count_at != kTopLevel) StoreUint32(out_.data() + count_at, uint32_t(out_.size() - count_at - 4));
}

void Writer::BeginBundle(uint64_t time_tag) {
  assert(next_tag_ == 0 && "a bundle inside a message");
  BeginElement();
  out_.insert(out_.end(), kBundleTag, kBundleTag + sizeof kBundleTag);
  AppendUint32(out_, uint32_t(time_tag >> 32));
  AppendUint32(out_, uint32_t(time_tag));
}

void Writer::EndBundle() {
  assert(next_tag_ == 0 && "a bundle ended inside a message");
  EndElement();
}

void Writer::BeginMessage(std::string_view address, std::string_view type_tags) {
  assert(next_tag_ == 0 && "a message inside a message");
  assert(address.starts_with('/') && type_tags.find_first_not_of("ifs") == std::string_view::npos);
  BeginElement();
  AppendString(out_, address);
  const size_t tags_at = out_.size();
  out_.push_back(',');
  out_.insert(out_.end(), type_tags.begin(), type_tags.end());
  out_.resize(tags_at + PaddedBytes(1 + type_tags.size()));
  next_tag_ = tags_at + 1;
}

void Writer::Next(char tag) {
  assert(next_tag_ != 0 && out_[next_tag_] == uint8_t(tag) && "a value its type tag does not announce");
  (void)tag;
  ++next_tag_;
}

size_t Writer::Int32(int32_t value) {
  Next('i');
  AppendUint32(out_, uint32_t(value));
  return out_.size() - 4;
}

size_t Writer::Float32(float value) {
  Next('f');
  AppendUint32(out_, std::bit_cast<uint32_t>(value));
  return out_.size() - 4;
}

size_t Writer::String(std::string_view text) {
  Next('s');
  const size_t at = out_.size();
  AppendString(out_, text);
  return at;
}

void Writer::EndMessage() {
  assert(next_tag_ != 0 && out_[next_tag_] == 0 && "a message ended before its last value");
  next_tag_ = 0;
  EndElement();
}

Status DecodePacket(std::span<const uint8_t> packet, std::vector<Message>* out) {
  return Decoder(packet, out).Decode();
}

}  // namespace mimic::capture::osc
