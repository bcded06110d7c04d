#include "mimic/core/text_file.h"

#include <fstream>
#include <sstream>
#include <system_error>

namespace mimic {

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

Status WriteTextFile(const std::filesystem::path& path, std::string_view text) {
  return WriteFileAtomically(path, text);
}

Result<std::string> ReadTextFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path.string() + ": cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return IoError(path.string() + ": read failed");
  return text.str();
}

}  // namespace mimic
