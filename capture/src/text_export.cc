#include "mimic/capture/text_export.h"

#include <charconv>
#include <cstdio>
#include <cstring>
#include <string>

namespace mimic::capture {
namespace {

// Buffered text output with shortest round-trip number formatting (std::to_chars), so exported
// values read back exactly and large takes export at disk speed.
class TextFile {
 public:
  explicit TextFile(const std::filesystem::path& path) : path_(path) {
    file_ = std::fopen(path.c_str(), "wb");
  }
  ~TextFile() {
    if (file_ != nullptr) std::fclose(file_);
  }
  TextFile(const TextFile&) = delete;
  TextFile& operator=(const TextFile&) = delete;

  bool is_open() const { return file_ != nullptr; }
  void Put(std::string_view s) {
    buffer_.append(s);
    MaybeDrain();
  }
  void Put(char c) { buffer_.push_back(c); }
  void Number(double v) {
    char tmp[32];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    buffer_.append(tmp, r.ptr);
  }
  void Integer(int64_t v) {
    char tmp[24];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    buffer_.append(tmp, r.ptr);
  }
  void EndLine() {
    buffer_.push_back('\n');
    MaybeDrain();
  }
  Status Close() {
    Drain();
    const bool failed = std::ferror(file_) != 0;
    const bool closed = std::fclose(file_) == 0;
    file_ = nullptr;
    if (failed || !closed) return IoError(path_.string() + ": write failed: " + std::strerror(errno));
    return Status::Ok();
  }

 private:
  void MaybeDrain() {
    if (buffer_.size() > (1u << 20)) Drain();
  }
  void Drain() {
    std::fwrite(buffer_.data(), 1, buffer_.size(), file_);
    buffer_.clear();
  }

  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
  std::string buffer_;
};

Status OpenError(const std::filesystem::path& path) {
  return IoError(path.string() + ": cannot create: " + std::strerror(errno));
}

// Seconds since frame number 1, the time base C3D events use.
double FrameTime(const Session& s, int64_t frame) {
  return double(s.first_frame_number - 1 + frame) / s.point_rate_hz;
}

// One row a frame: frame number, time, then x y z per marker, empty where the sample is missing.
void WriteRows(const Session& session, char separator, TextFile* out) {
  for (int64_t f = 0; f < session.frame_count(); ++f) {
    out->Integer(session.first_frame_number + f);
    out->Put(separator);
    out->Number(FrameTime(session, f));
    for (const MarkerPoint& m : session.Frame(f)) {
      for (int k = 0; k < 3; ++k) {
        out->Put(separator);
        if (m.valid) out->Number(m.position_mm[k]);
      }
    }
    out->EndLine();
  }
}

}  // namespace

Status WriteTrc(const std::filesystem::path& path, const Session& session) {
  MIMIC_RETURN_IF_ERROR(session.Validate());
  TextFile out(path);
  if (!out.is_open()) return OpenError(path);
  const int64_t frames = session.frame_count();
  const size_t markers = session.marker_count();
  out.Put("PathFileType\t4\t(X/Y/Z)\t");
  out.Put(path.filename().string());
  out.EndLine();
  out.Put(
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames");
  out.EndLine();
  for (int i = 0; i < 2; ++i) {
    out.Number(session.point_rate_hz);
    out.Put('\t');
  }
  out.Integer(frames);
  out.Put('\t');
  out.Integer(int64_t(markers));
  out.Put("\tmm\t");
  out.Number(session.point_rate_hz);
  out.Put('\t');
  out.Integer(session.first_frame_number);
  out.Put('\t');
  out.Integer(frames);
  out.EndLine();
  out.Put("Frame#\tTime");
  for (const auto& label : session.labels) {
    out.Put('\t');
    out.Put(label);
    out.Put("\t\t");
  }
  out.EndLine();
  out.Put("\t");
  for (size_t i = 1; i <= markers; ++i) {
    for (const char* axis : {"\tX", "\tY", "\tZ"}) {
      out.Put(axis);
      out.Integer(int64_t(i));
    }
  }
  out.EndLine();
  out.EndLine();
  WriteRows(session, '\t', &out);
  return out.Close();
}

Status WriteCsv(const std::filesystem::path& path, const Session& session) {
  MIMIC_RETURN_IF_ERROR(session.Validate());
  TextFile out(path);
  if (!out.is_open()) return OpenError(path);
  out.Put("frame,time_s");
  for (const auto& label : session.labels) {
    for (const char* axis : {"_x", "_y", "_z"}) {
      out.Put(',');
      // Quote labels that would break the row.
      const bool quote = label.find_first_of(",\"") != std::string::npos;
      if (quote) out.Put('"');
      for (char c : label) {
        if (c == '"') out.Put('"');
        out.Put(c);
      }
      out.Put(axis);
      if (quote) out.Put('"');
    }
  }
  out.EndLine();
  WriteRows(session, ',', &out);
  return out.Close();
}

}  // namespace mimic::capture
