// Word decoding for the three processor formats C3D files come in. Internal to capture/.
#pragma once

#include <cstdint>
#include <cstring>

#include "mimic/capture/c3d_reader.h"

namespace mimic::capture::c3d {

inline constexpr uint64_t kBlockBytes = 512;
inline constexpr uint8_t kKeyByte = 0x50;
inline constexpr int kEventLabelKey = 0x3039;
inline constexpr int kMaxHeaderEvents = 18;

inline uint16_t LittleU16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint16_t BigU16(const uint8_t* p) { return uint16_t((p[0] << 8) | p[1]); }

inline float BitsToFloat(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Intel: little-endian IEEE.
struct IntelWords {
  static uint16_t U16(const uint8_t* p) { return LittleU16(p); }
  static float F32(const uint8_t* p) {
    return BitsToFloat(uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24);
  }
};

// DEC (VAX F_floating): little-endian integers; a float is two little-endian 16-bit halves in
// swapped order, with an exponent bias two higher than IEEE, hence the division by 4.
struct DecWords {
  static uint16_t U16(const uint8_t* p) { return LittleU16(p); }
  static float F32(const uint8_t* p) {
    const uint32_t bits = uint32_t(LittleU16(p)) << 16 | LittleU16(p + 2);
    if (((bits >> 23) & 0xFF) == 0) return 0.0f;
    return BitsToFloat(bits) * 0.25f;
  }
};

// SGI/MIPS: big-endian IEEE.
struct MipsWords {
  static uint16_t U16(const uint8_t* p) { return BigU16(p); }
  static float F32(const uint8_t* p) {
    return BitsToFloat(uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]));
  }
};

// Runtime dispatch for the few places outside hot loops.
inline uint16_t U16(C3dProcessor processor, const uint8_t* p) {
  return processor == C3dProcessor::kMips ? MipsWords::U16(p) : IntelWords::U16(p);
}
inline int16_t I16(C3dProcessor processor, const uint8_t* p) { return int16_t(U16(processor, p)); }
inline float F32(C3dProcessor processor, const uint8_t* p) {
  switch (processor) {
    case C3dProcessor::kDec: return DecWords::F32(p);
    case C3dProcessor::kMips: return MipsWords::F32(p);
    case C3dProcessor::kIntel: break;
  }
  return IntelWords::F32(p);
}

}  // namespace mimic::capture::c3d
