// What the durable writers (the C3D stream writer, the journal) share: error text naming the file
// and the OS's reason, and syncing a new file's folder so the file survives power loss.
#pragma once

#include <filesystem>
#include <string>

#include "mimic/core/status.h"

namespace mimic::capture {

// "PATH: WHAT: strerror(errno)".
std::string Errno(const std::string& what, const std::filesystem::path& path);

// Makes a file's directory entry durable, so a created or renamed file survives power loss.
Status SyncDirectory(const std::filesystem::path& file);

}  // namespace mimic::capture
