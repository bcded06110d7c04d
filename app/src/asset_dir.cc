#include "mimic/app/asset_dir.h"

#include <unistd.h>

#include <cstdlib>
#include <system_error>

namespace mimic::app {

std::filesystem::path AssetDir() {
  if (const char* env = std::getenv("MIMIC_ASSETS")) return env;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "share" / "mimic" / "assets";
    if (std::filesystem::is_directory(installed)) return installed;
  }
  return MIMIC_SOURCE_ASSET_DIR;
}

}  // namespace mimic::app
