// Where tests find their data: tests/data in the repository, and the externally held C3D samples
// whose licence keeps them out of it.
#pragma once

#include <cstdlib>
#include <filesystem>

namespace mimic::testing {

inline std::filesystem::path TestDataDir() {
  const char* dir = std::getenv("MIMIC_TEST_DATA");
  return dir != nullptr ? std::filesystem::path(dir) : std::filesystem::path(MIMIC_TEST_DATA_DEFAULT);
}

// Empty when the folder is not there; tests that need it skip.
inline std::filesystem::path SharedC3dDir() {
  const char* dir = std::getenv("MIMIC_SHARED_C3D_DIR");
  if (dir == nullptr) dir = MIMIC_SHARED_C3D_DIR_DEFAULT;
  if (!std::filesystem::is_directory(dir)) return {};
  return dir;
}

// The face model's artist targets (expression OBJs), kept outside the repository for size; empty
// when absent, and the tests that need them skip.
inline std::filesystem::path SharedFaceDir() {
  const char* dir = std::getenv("MIMIC_SHARED_FACE_DIR");
  if (dir == nullptr) dir = MIMIC_SHARED_FACE_DIR_DEFAULT;
  if (!std::filesystem::is_directory(dir)) return {};
  return dir;
}

}  // namespace mimic::testing
