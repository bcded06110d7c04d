#include "durable_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace mimic::capture {

std::string Errno(const std::string& what, const std::filesystem::path& path) {
  return path.string() + ": " + what + ": " + std::strerror(errno);
}

Status SyncDirectory(const std::filesystem::path& file) {
  const std::filesystem::path dir = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return IoError(Errno("cannot open the folder to sync it", dir));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return IoError(Errno("cannot sync the folder", dir));
  return Status::Ok();
}

}  // namespace mimic::capture
