// Where the shipped assets are: the face model and its rig, poses and marker layout, the bundled
// takes.
#pragma once

#include <filesystem>

namespace mimic::app {

// $MIMIC_ASSETS, else next to an installed binary (share/mimic/assets), else the source tree the
// program was built from.
std::filesystem::path AssetDir();

}  // namespace mimic::app
