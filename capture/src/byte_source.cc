#include "byte_source.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace mimic::capture {
namespace {

class FileSource final : public ByteSource {
 public:
  FileSource(int fd, uint64_t size, std::string name) : fd_(fd), size_(size), name_(std::move(name)) {}
  ~FileSource() override { ::close(fd_); }
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;

  uint64_t size() const override { return size_; }

  Status ReadAt(uint64_t offset, std::span<uint8_t> out) override {
    size_t done = 0;
    while (done < out.size()) {
      const ssize_t n = ::pread(fd_, out.data() + done, out.size() - done, off_t(offset + done));
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        return IoError(name_ + ": read at byte " + std::to_string(offset + done) + ": " +
                       std::strerror(errno));
      }
      if (n == 0) {
        return DataLoss(name_ + ": file ends at byte " + std::to_string(offset + done) + ", expected " +
                        std::to_string(out.size() - done) + " more bytes");
      }
      done += size_t(n);
    }
    return Status::Ok();
  }

 private:
  int fd_;
  uint64_t size_;
  std::string name_;
};

class BufferSource final : public ByteSource {
 public:
  BufferSource(std::span<const uint8_t> bytes, std::string name) : bytes_(bytes), name_(std::move(name)) {}
  uint64_t size() const override { return bytes_.size(); }
  Status ReadAt(uint64_t offset, std::span<uint8_t> out) override {
    if (offset > bytes_.size() || out.size() > bytes_.size() - offset) {
      return DataLoss(name_ + ": data ends at byte " + std::to_string(bytes_.size()) + ", read of " +
                      std::to_string(out.size()) + " bytes at byte " + std::to_string(offset));
    }
    if (!out.empty()) std::memcpy(out.data(), bytes_.data() + offset, out.size());
    return Status::Ok();
  }

 private:
  std::span<const uint8_t> bytes_;
  std::string name_;
};

}  // namespace

Result<std::unique_ptr<ByteSource>> OpenFileSource(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    const std::string what = path.string() + ": cannot open: " + std::strerror(err);
    return err == ENOENT ? NotFound(what) : IoError(what);
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return IoError(path.string() + ": not a regular file");
  }
  return std::unique_ptr<ByteSource>(std::make_unique<FileSource>(fd, uint64_t(st.st_size), path.string()));
}

std::unique_ptr<ByteSource> MemorySource(std::span<const uint8_t> bytes, std::string name) {
  return std::make_unique<BufferSource>(bytes, std::move(name));
}

}  // namespace mimic::capture
