// The calibration board: a grid of standard tag36h11 AprilTags (1-bit black border, white quiet
// zone, no squares between the tags) as libapriltag detects them, its corner points in the board
// frame, and its printable renderings. On disk `BOARD.json` (`"format": "mimic-board"`) describes
// the layout so the calibration commands read the same board that was printed.
//
// Board frame (mm): origin at the bottom-left corner of the black square of the bottom-left tag,
// x to the right and y up on the printed sheet, z out of the printed face (so a board lying face up
// on the floor has z up). Tags are numbered row-major from the bottom-left, starting at
// `first_id`; tag t (counted from 0) owns the point ids 4t..4t+3, its black square's corners in the
// order bottom-left, bottom-right, top-right, top-left (counter-clockwise in the board frame).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::calib {

// tag36h11 holds 587 codes.
inline constexpr int kTag36h11Codes = 587;

struct BoardOptions {
  int columns = 6;
  int rows = 6;
  double tag_size_mm = 30.0;  // edge of a tag's black square (8 of its 10 bits)
  double spacing = 0.3;       // white gap between neighbouring black squares, as a fraction of tag_size_mm
  int first_id = 0;           // tag36h11 id of the bottom-left tag
  double margin_mm = 10.0;    // white border around the grid on the printed sheet

  // Columns and rows 1..100, tag ids within tag36h11, a gap of at least two bits (each tag's white
  // quiet zone) and a margin of at least one bit, finite positive sizes.
  Status Validate() const;

  int tag_count() const { return columns * rows; }
  int point_count() const { return 4 * tag_count(); }
  double pitch_mm() const { return tag_size_mm * (1.0 + spacing); }
  // Extent of the tag grid (black squares only) and of the printed sheet with its margin.
  double grid_width_mm() const { return columns * pitch_mm() - spacing * tag_size_mm; }
  double grid_height_mm() const { return rows * pitch_mm() - spacing * tag_size_mm; }
  double sheet_width_mm() const { return grid_width_mm() + 2.0 * margin_mm; }
  double sheet_height_mm() const { return grid_height_mm() + 2.0 * margin_mm; }

  // The point id of `corner` (0..3) of tag36h11 id `tag_id`; -1 when the tag is not on the board.
  int PointId(int tag_id, int corner) const;
};

// Every point's position (mm, z = 0), indexed by point id.
std::vector<Eigen::Vector3d> BoardPoints(const BoardOptions& options);

// An axis-aligned black rectangle of the printed board, in the board frame (mm).
struct BoardRect {
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;  // x0 < x1, y0 < y1
};
// The black area of the board as few rectangles (runs of black bits merged along rows), from
// libapriltag's tag36h11 codes. Both the image and the PDF are drawn from these.
std::vector<BoardRect> BoardBlackRects(const BoardOptions& options);

// An 8-bit grey image, rows top to bottom, no padding.
struct BoardImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;
  double pixels_per_mm = 0.0;
  BoardOptions board;

  // Where a board point lies in the image, in OpenCV's convention (centre of the top-left pixel at
  // (0, 0)); the sheet's top-left corner is at (-0.5, -0.5).
  Eigen::Vector2d PixelOf(const Eigen::Vector3d& board_mm) const;
};

// The whole sheet (grid and margin) at `pixels_per_mm`, anti-aliased by exact area coverage so the
// corners sit where PixelOf() says to a small fraction of a pixel. Image size is the sheet rounded
// up to whole pixels (the extra fraction is white at the right and bottom). Fails on invalid
// options or an image over 400 megapixels.
Result<BoardImage> RenderBoard(const BoardOptions& options, double pixels_per_mm);

// The board as a one-page PDF of exactly the sheet's size, drawn as vector rectangles.
Status WriteBoardPdf(const std::filesystem::path& path, const BoardOptions& options);
// The board as a grey PNG at `dpi` whose pHYs chunk records the resolution, so it prints at scale.
Status WriteBoardPng(const std::filesystem::path& path, const BoardOptions& options, double dpi);

// The board's fields as BOARD.json and the calibration file hold them: "family" ("tag36h11"),
// "columns", "rows", "tag_size_mm", "spacing", "first_id", "margin_mm".
nlohmann::ordered_json BoardToJson(const BoardOptions& options);
// Reads those fields ("margin_mm" may be left out); `where` prefixes errors ("rig.json.board").
Result<BoardOptions> BoardFromJson(const nlohmann::json& object, std::string_view where);
// BOARD.json: "format": "mimic-board", "version": 1 and the board's fields. Errors name the
// source and the field ("BOARD.json.tag_size_mm: missing").
Result<BoardOptions> ParseBoardJson(std::string_view text, std::string_view source);
Result<BoardOptions> ReadBoardJson(const std::filesystem::path& path);
// Written atomically (a temporary file renamed over `path`).
Status WriteBoardJson(const std::filesystem::path& path, const BoardOptions& options);

}  // namespace mimic::calib
