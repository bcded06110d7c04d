// What the commands that drive the face from a cleaned take (retarget, solve, export) load first:
// the shipped face, the take, its template and the marker set (the shipped layout's by default).
#pragma once

#include <string>

#include "face_render.h"
#include "mimic/capture/c3d_reader.h"
#include "mimic/retarget/marker_set.h"
#include "mimic/tracking/marker_template.h"

namespace CLI {
class App;
}

namespace mimic::app {

// The take, its template and the marker set, as the commands name them on the command line.
struct TakeArgs {
  std::string take, template_path, markerset;
};
void AddTakeOptions(CLI::App* cmd, TakeArgs* args);

struct TakeInputs {
  ShippedFace face;
  tracking::MarkerTemplate marker_template;
  retarget::MarkerSet marker_set;
  capture::C3dTake take;
};

// The take's reader warnings go to stderr, prefixed with `command`.
Result<TakeInputs> LoadTakeInputs(const std::string& command, const TakeArgs& args);

}  // namespace mimic::app
