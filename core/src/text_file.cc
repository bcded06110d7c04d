#include "mimic/core/text_file.h"

#include <fstream>
#include <sstream>

namespace mimic {

Status WriteTextFile(const std::filesystem::path& path, std::string_view text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return IoError(path.string() + ": cannot create");
  out.write(text.data(), std::streamsize(text.size()));
  out.flush();
  if (!out) return IoError(path.string() + ": write failed");
  return Status::Ok();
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
