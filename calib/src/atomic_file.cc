#include "atomic_file.h"

#include <fstream>
#include <system_error>

namespace mimic::calib {

Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes) {
  std::filesystem::path partial = path;
  partial += ".partial";
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    if (!out) return IoError(path.string() + ": cannot create " + partial.string());
    out.write(bytes.data(), std::streamsize(bytes.size()));
    if (!out.flush()) {
      out.close();
      std::error_code ignored;
      std::filesystem::remove(partial, ignored);
      return IoError(path.string() + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(partial, ignored);
    return IoError(path.string() + ": cannot replace: " + ec.message());
  }
  return Status::Ok();
}

}  // namespace mimic::calib
