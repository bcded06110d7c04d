// Random access to the bytes of a file or of a memory buffer, so one parser serves files on disk,
// tests and fuzzers alike.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

#include "mimic/core/status.h"

namespace mimic::capture {

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual uint64_t size() const = 0;
  // Reads exactly out.size() bytes at `offset`; fails when they are not all there.
  virtual Status ReadAt(uint64_t offset, std::span<uint8_t> out) = 0;
};

Result<std::unique_ptr<ByteSource>> OpenFileSource(const std::filesystem::path& path);
// `name` is what read errors call the buffer, as they call a file by its path.
std::unique_ptr<ByteSource> MemorySource(std::span<const uint8_t> bytes, std::string name);

}  // namespace mimic::capture
