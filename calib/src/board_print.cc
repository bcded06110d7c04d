// Printable boards: a minimal one-page PDF of filled rectangles, and a PNG with its resolution.
#include <array>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "mimic/calib/board.h"
#include "mimic/core/text_file.h"

namespace mimic::calib {
namespace {

constexpr double kPointsPerMm = 72.0 / 25.4;

// PNG's CRC-32 (ISO 3309, reflected polynomial 0xEDB88320) over a chunk's type and data.
uint32_t Crc32(const uint8_t* data, size_t size) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void AppendBigEndian(std::vector<uint8_t>* out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out->push_back(uint8_t(v >> shift));
}

// The pHYs chunk: pixels per metre on both axes.
std::vector<uint8_t> PhysChunk(double dpi) {
  const auto per_metre = uint32_t(std::lround(dpi / 0.0254));
  std::vector<uint8_t> chunk;
  AppendBigEndian(&chunk, 9);
  for (char c : std::string("pHYs")) chunk.push_back(uint8_t(c));
  AppendBigEndian(&chunk, per_metre);
  AppendBigEndian(&chunk, per_metre);
  chunk.push_back(1);  // unit: metre
  AppendBigEndian(&chunk, Crc32(chunk.data() + 4, chunk.size() - 4));
  return chunk;
}

std::string Pt(double mm) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.4f", mm * kPointsPerMm);
  return text;
}

}  // namespace

Status WriteBoardPdf(const std::filesystem::path& path, const BoardOptions& options) {
  if (Status valid = options.Validate(); !valid.ok())
    return InvalidArgument(path.string() + ": " + valid.message());
  // PDF's user space has y up, as the board frame; the sheet's bottom-left corner is the origin.
  std::string content = "0 g\n";
  for (const BoardRect& r : BoardBlackRects(options)) {
    content += Pt(r.x0 + options.margin_mm) + " " + Pt(r.y0 + options.margin_mm) + " " + Pt(r.x1 - r.x0) +
               " " + Pt(r.y1 - r.y0) + " re\n";
  }
  content += "f\n";
  const std::vector<std::string> objects = {
      "<< /Type /Catalog /Pages 2 0 R >>",
      "<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
      "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 " + Pt(options.sheet_width_mm()) + " " +
          Pt(options.sheet_height_mm()) + "] /Resources << >> /Contents 4 0 R >>",
      "<< /Length " + std::to_string(content.size()) + " >>\nstream\n" + content + "endstream",
  };
  std::string pdf = "%PDF-1.4\n";
  std::vector<size_t> offsets;
  for (size_t i = 0; i < objects.size(); ++i) {
    offsets.push_back(pdf.size());
    pdf += std::to_string(i + 1) + " 0 obj\n" + objects[i] + "\nendobj\n";
  }
  const size_t xref = pdf.size();
  pdf += "xref\n0 " + std::to_string(objects.size() + 1) + "\n0000000000 65535 f \n";
  for (size_t offset : offsets) {
    char line[24];
    std::snprintf(line, sizeof(line), "%010zu 00000 n \n", offset);
    pdf += line;
  }
  pdf += "trailer\n<< /Size " + std::to_string(objects.size() + 1) + " /Root 1 0 R >>\nstartxref\n" +
         std::to_string(xref) + "\n%%EOF\n";
  return WriteFileAtomically(path, pdf);
}

Status WriteBoardPng(const std::filesystem::path& path, const BoardOptions& options, double dpi) {
  if (!(dpi >= 10.0 && dpi <= 10000.0)) {
    return InvalidArgument(path.string() + ": dpi must lie within 10..10000, got " + std::to_string(dpi));
  }
  auto image = RenderBoard(options, dpi / 25.4);
  if (!image.ok()) return InvalidArgument(path.string() + ": " + image.status().message());
  std::vector<uint8_t> png;
  try {
    const cv::Mat mat(image->height, image->width, CV_8UC1, image->pixels.data());
    if (!cv::imencode(".png", mat, png)) return IoError(path.string() + ": PNG encoding failed");
  } catch (const cv::Exception& e) {
    return IoError(path.string() + ": PNG encoding failed: " + e.what());
  }
  // The signature (8 bytes) and IHDR (25 bytes) come first; pHYs must precede the image data.
  constexpr size_t kAfterHeader = 8 + 25;
  if (png.size() < kAfterHeader) return IoError(path.string() + ": PNG encoding produced too few bytes");
  const std::vector<uint8_t> phys = PhysChunk(dpi);
  png.insert(png.begin() + kAfterHeader, phys.begin(), phys.end());
  return WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace mimic::calib
