// The parameter section of a C3D file as a tree of groups and parameters. Values are held in
// Intel order (little-endian, IEEE floats) whatever processor wrote the file, so groups read from
// a DEC or SGI file can be written back unchanged into an Intel file.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace mimic::capture {

enum class C3dType : int8_t { kChar = -1, kByte = 1, kInt16 = 2, kFloat = 4 };

struct C3dParameter {
  std::string name;
  std::string description;
  C3dType type = C3dType::kChar;
  std::vector<int> dimensions;  // Fortran order; empty for a scalar
  std::vector<uint8_t> data;    // element_count() * element_size() bytes
  bool locked = false;
  uint64_t file_offset = 0;  // where the record starts in the file read, for messages

  size_t element_size() const;
  size_t element_count() const;

  // Element i as a number (byte unsigned, int16 signed, float); nullopt when out of range or
  // the parameter holds characters.
  std::optional<double> Number(size_t i = 0) const;
  // Element i of an integer parameter read as unsigned 16-bit, for counts that C3D stores in an
  // int16 but means unsigned (POINT:USED, POINT:FRAMES, DATA_START). Floats are truncated.
  std::optional<uint32_t> Count(size_t i = 0) const;
  std::vector<double> Numbers() const;
  // Character data with dimensions (length, n...): the n strings, trailing blanks and NULs removed.
  std::vector<std::string> Strings() const;

  static C3dParameter Chars(std::string name,
                            const std::vector<std::string>& values,
                            std::string description = {});
  static C3dParameter Int16s(std::string name, const std::vector<int>& values, std::string description = {});
  static C3dParameter Floats(std::string name,
                             const std::vector<float>& values,
                             std::string description = {});
  static C3dParameter Int16(std::string name, int value, std::string description = {});
  static C3dParameter Float(std::string name, float value, std::string description = {});
};

struct C3dGroup {
  int id = 0;  // positive; stored negated in the file
  std::string name;
  std::string description;
  bool locked = false;
  std::vector<C3dParameter> parameters;

  const C3dParameter* Find(std::string_view parameter) const;
};

// Group and parameter names compare without regard to case, as C3D readers commonly do.
class C3dParameters {
 public:
  std::vector<C3dGroup> groups;

  // Looks in every group of that name: files may repeat a group name (two PROCESSING groups).
  const C3dParameter* Find(std::string_view group, std::string_view parameter) const;
  const C3dGroup* FindGroup(std::string_view group) const;
  C3dGroup& GetOrAddGroup(std::string_view group, std::string_view description = {});
  // Replaces a parameter of that name in the first group of that name, or adds it.
  void Set(std::string_view group, C3dParameter parameter);
  void Remove(std::string_view group, std::string_view parameter);
  void RemoveGroup(std::string_view group);
  // Strings of NAME, NAME2, NAME3... concatenated: how C3D stores more than 255 entries.
  std::vector<std::string> ConcatenatedStrings(std::string_view group, std::string_view name) const;
  std::vector<double> ConcatenatedNumbers(std::string_view group, std::string_view name) const;
};

bool C3dNameEquals(std::string_view a, std::string_view b);

}  // namespace mimic::capture
