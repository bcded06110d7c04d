// Plain-text exports of a take: TRC as OpenSim and Motion Analysis tools read it, and CSV with
// one row a frame for spreadsheets and scripts. Missing samples are empty fields.
#pragma once

#include <filesystem>

#include "mimic/core/session.h"
#include "mimic/core/status.h"

namespace mimic::capture {

Status WriteTrc(const std::filesystem::path& path, const Session& session);

// Header `frame,time_s,<label>_x,<label>_y,<label>_z,...`; positions in mm.
Status WriteCsv(const std::filesystem::path& path, const Session& session);

}  // namespace mimic::capture
