// Replacing a file so a reader never sees half of it: the bytes go to `<path>.partial`, which is
// flushed and renamed over `path`.
#pragma once

#include <filesystem>
#include <string_view>

#include "mimic/core/status.h"

namespace mimic::calib {

Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace mimic::calib
