// Little-endian loads and stores of integers and floats, whatever the host's byte order.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace mimic::capture {

template <typename T>
using LittleEndianBits = std::conditional_t<
    sizeof(T) == 1,
    uint8_t,
    std::conditional_t<sizeof(T) == 2, uint16_t, std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>;

template <typename T>
T LoadLittleEndian(const uint8_t* p) {
  LittleEndianBits<T> bits = 0;
  for (size_t i = 0; i < sizeof(T); ++i) {
    bits = LittleEndianBits<T>(bits | LittleEndianBits<T>(p[i]) << (8 * i));
  }
  return std::bit_cast<T>(bits);
}

template <typename T>
void StoreLittleEndian(uint8_t* p, T value) {
  const auto bits = std::bit_cast<LittleEndianBits<T>>(value);
  for (size_t i = 0; i < sizeof(T); ++i) p[i] = uint8_t(bits >> (8 * i));
}

}  // namespace mimic::capture
