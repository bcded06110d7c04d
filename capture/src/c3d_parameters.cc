#include "mimic/capture/c3d_parameters.h"

#include <algorithm>
#include <cstring>
#include <numeric>

namespace mimic::capture {

bool C3dNameEquals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           auto upper = [](char c) { return (c >= 'a' && c <= 'z') ? char(c - 32) : c; };
           return upper(x) == upper(y);
         });
}

size_t C3dParameter::element_size() const { return size_t(type == C3dType::kChar ? 1 : int(type)); }

size_t C3dParameter::element_count() const {
  return std::accumulate(
      dimensions.begin(), dimensions.end(), size_t{1}, [](size_t n, int d) { return n * size_t(d); });
}

std::optional<double> C3dParameter::Number(size_t i) const {
  if (type == C3dType::kChar || (i + 1) * element_size() > data.size()) return std::nullopt;
  const uint8_t* p = data.data() + i * element_size();
  switch (type) {
    case C3dType::kByte: return double(p[0]);
    case C3dType::kInt16: return double(int16_t(uint16_t(p[0] | (p[1] << 8))));
    case C3dType::kFloat: {
      float f;
      std::memcpy(&f, p, 4);
      return double(f);
    }
    case C3dType::kChar: break;
  }
  return std::nullopt;
}

std::optional<uint32_t> C3dParameter::Count(size_t i) const {
  if (type == C3dType::kInt16 && (i + 1) * 2 <= data.size()) {
    return uint32_t(data[2 * i] | (data[2 * i + 1] << 8));
  }
  const auto n = Number(i);
  if (!n || !(*n >= 0.0) || *n > 4294967295.0) return std::nullopt;
  return uint32_t(*n);
}

std::vector<double> C3dParameter::Numbers() const {
  std::vector<double> out;
  if (type == C3dType::kChar) return out;
  const size_t n = data.size() / element_size();
  out.reserve(n);
  for (size_t i = 0; i < n; ++i) out.push_back(*Number(i));
  return out;
}

std::vector<std::string> C3dParameter::Strings() const {
  std::vector<std::string> out;
  if (type != C3dType::kChar) return out;
  const size_t length = dimensions.empty() ? data.size() : size_t(dimensions[0]);
  const size_t count = length == 0 ? 0 : std::min(data.size() / length, element_count() / length);
  for (size_t i = 0; i < count; ++i) {
    std::string s(reinterpret_cast<const char*>(data.data()) + i * length, length);
    s.erase(std::find_if(s.rbegin(), s.rend(), [](char c) { return c != ' ' && c != '\0'; }).base(), s.end());
    out.push_back(std::move(s));
  }
  return out;
}

C3dParameter C3dParameter::Chars(std::string name,
                                 const std::vector<std::string>& values,
                                 std::string description) {
  C3dParameter p;
  p.name = std::move(name);
  p.description = std::move(description);
  p.type = C3dType::kChar;
  size_t length = 1;
  for (const auto& v : values) length = std::max(length, v.size());
  length = std::min<size_t>(length, 255);
  if (values.size() == 1) {
    p.dimensions = {int(length)};
  } else {
    p.dimensions = {int(length), int(values.size())};
  }
  p.data.assign(length * values.size(), uint8_t(' '));
  for (size_t i = 0; i < values.size(); ++i) {
    std::memcpy(p.data.data() + i * length, values[i].data(), std::min(length, values[i].size()));
  }
  return p;
}

C3dParameter C3dParameter::Int16s(std::string name, const std::vector<int>& values, std::string description) {
  C3dParameter p;
  p.name = std::move(name);
  p.description = std::move(description);
  p.type = C3dType::kInt16;
  p.dimensions = {int(values.size())};
  for (int v : values) {
    p.data.push_back(uint8_t(v & 0xFF));
    p.data.push_back(uint8_t((v >> 8) & 0xFF));
  }
  return p;
}

C3dParameter C3dParameter::Floats(std::string name,
                                  const std::vector<float>& values,
                                  std::string description) {
  C3dParameter p;
  p.name = std::move(name);
  p.description = std::move(description);
  p.type = C3dType::kFloat;
  p.dimensions = {int(values.size())};
  p.data.resize(values.size() * 4);
  if (!values.empty()) std::memcpy(p.data.data(), values.data(), p.data.size());
  return p;
}

C3dParameter C3dParameter::Int16(std::string name, int value, std::string description) {
  C3dParameter p = Int16s(std::move(name), {value}, std::move(description));
  p.dimensions.clear();
  return p;
}

C3dParameter C3dParameter::Float(std::string name, float value, std::string description) {
  C3dParameter p = Floats(std::move(name), {value}, std::move(description));
  p.dimensions.clear();
  return p;
}

const C3dParameter* C3dGroup::Find(std::string_view parameter) const {
  for (const auto& p : parameters) {
    if (C3dNameEquals(p.name, parameter)) return &p;
  }
  return nullptr;
}

const C3dParameter* C3dParameters::Find(std::string_view group, std::string_view parameter) const {
  for (const auto& g : groups) {
    if (!C3dNameEquals(g.name, group)) continue;
    if (const auto* p = g.Find(parameter)) return p;
  }
  return nullptr;
}

const C3dGroup* C3dParameters::FindGroup(std::string_view group) const {
  for (const auto& g : groups) {
    if (C3dNameEquals(g.name, group)) return &g;
  }
  return nullptr;
}

C3dGroup& C3dParameters::GetOrAddGroup(std::string_view group, std::string_view description) {
  for (auto& g : groups) {
    if (C3dNameEquals(g.name, group)) return g;
  }
  int next_id = 1;
  for (const auto& g : groups) next_id = std::max(next_id, g.id + 1);
  C3dGroup& added = groups.emplace_back();
  added.id = next_id;
  added.name = std::string(group);
  added.description = std::string(description);
  return added;
}

void C3dParameters::Set(std::string_view group, C3dParameter parameter) {
  C3dGroup& g = GetOrAddGroup(group);
  for (auto& p : g.parameters) {
    if (C3dNameEquals(p.name, parameter.name)) {
      p = std::move(parameter);
      return;
    }
  }
  g.parameters.push_back(std::move(parameter));
}

void C3dParameters::Remove(std::string_view group, std::string_view parameter) {
  for (auto& g : groups) {
    if (!C3dNameEquals(g.name, group)) continue;
    std::erase_if(g.parameters, [&](const C3dParameter& p) { return C3dNameEquals(p.name, parameter); });
  }
}

void C3dParameters::RemoveGroup(std::string_view group) {
  std::erase_if(groups, [&](const C3dGroup& g) { return C3dNameEquals(g.name, group); });
}

namespace {
std::string SuffixedName(std::string_view name, int index) {
  return index == 1 ? std::string(name) : std::string(name) + std::to_string(index);
}
}  // namespace

std::vector<std::string> C3dParameters::ConcatenatedStrings(std::string_view group,
                                                            std::string_view name) const {
  std::vector<std::string> out;
  for (int i = 1;; ++i) {
    const C3dParameter* p = Find(group, SuffixedName(name, i));
    if (p == nullptr) break;
    auto part = p->Strings();
    out.insert(out.end(), part.begin(), part.end());
  }
  return out;
}

std::vector<double> C3dParameters::ConcatenatedNumbers(std::string_view group, std::string_view name) const {
  std::vector<double> out;
  for (int i = 1;; ++i) {
    const C3dParameter* p = Find(group, SuffixedName(name, i));
    if (p == nullptr) break;
    auto part = p->Numbers();
    out.insert(out.end(), part.begin(), part.end());
  }
  return out;
}

}  // namespace mimic::capture
