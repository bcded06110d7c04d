// The reader against reference dumps made by two independent readers, for every real sample file:
// header, parameters, labels, counts, sampled frames and SHA-256 hashes of all point, residual
// and analog values (conventions in tests/data/c3d/SOURCES.md).
#include <gtest/gtest.h>
#include <openssl/evp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mimic/capture/c3d_reader.h"
#include "support/sample_files.h"

namespace mimic::capture {
namespace {

using nlohmann::json;

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new()) { EVP_DigestInit_ex(ctx_, EVP_sha256(), nullptr); }
  ~Sha256() { EVP_MD_CTX_free(ctx_); }
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void AddDouble(double v) {
    uint64_t bits;
    if (std::isnan(v)) {
      bits = 0x7FF8000000000000ull;
    } else {
      std::memcpy(&bits, &v, 8);
    }
    uint8_t le[8];
    for (int i = 0; i < 8; ++i) le[i] = uint8_t(bits >> (8 * i));
    EVP_DigestUpdate(ctx_, le, 8);
  }
  std::string Hex() {
    unsigned char digest[32];
    unsigned int n = 0;
    EVP_DigestFinal_ex(ctx_, digest, &n);
    static const char* kHex = "0123456789abcdef";
    std::string out;
    for (unsigned i = 0; i < n; ++i) {
      out += kHex[digest[i] >> 4];
      out += kHex[digest[i] & 15];
    }
    return out;
  }

 private:
  EVP_MD_CTX* ctx_;
};

using mimic::testing::C3dSample;

class C3dReference : public ::testing::TestWithParam<C3dSample> {
 protected:
  void SetUp() override {
    MIMIC_SKIP_IF_ABSENT(GetParam());
    const auto folder = mimic::testing::C3dSampleFolder(GetParam());
    std::ifstream in(folder / "reference" / (GetParam().name + ".json"));
    ASSERT_TRUE(in) << "no reference dump for " << GetParam().name;
    ref_ = json::parse(in);
    auto take = ReadC3d(folder / (GetParam().name + ".c3d"));
    ASSERT_TRUE(take.ok()) << take.status().ToString();
    take_ = std::move(take.value());
  }

  json ref_;
  C3dTake take_;
};

TEST_P(C3dReference, HeaderMatches) {
  const C3dHeader& h = take_.info.header;
  const json& r = ref_["header"];
  EXPECT_EQ(h.parameter_block, r["parameter_block"]);
  EXPECT_EQ(h.point_count, r["point_count"]);
  EXPECT_EQ(h.analog_measurements_per_frame, r["analog_measurements_per_frame"]);
  EXPECT_EQ(h.first_frame, r["first_frame"]);
  EXPECT_EQ(h.last_frame, r["last_frame"]);
  EXPECT_EQ(h.max_interpolation_gap, r["max_interpolation_gap"]);
  EXPECT_EQ(double(h.scale_factor), r["scale_factor"].get<double>());
  EXPECT_EQ(h.data_start_block, r["data_start_block"]);
  EXPECT_EQ(h.analog_samples_per_frame, r["analog_samples_per_frame"]);
  EXPECT_EQ(double(h.frame_rate), r["frame_rate"].get<double>());
  EXPECT_EQ(h.label_range_key, std::stoi(r["label_range_key_word148"].get<std::string>(), nullptr, 16));
  EXPECT_EQ(h.event_label_key, std::stoi(r["event_label_key_word150"].get<std::string>(), nullptr, 16));
  ASSERT_EQ(h.events.size(), r["event_count"].get<size_t>());
  for (size_t i = 0; i < h.events.size(); ++i) {
    EXPECT_EQ(double(h.events[i].time_s), r["events"][i]["time_s"].get<double>());
    EXPECT_EQ(h.events[i].displayed, r["events"][i]["display_flag"].get<int>() != 0);
    EXPECT_EQ(h.events[i].label, r["events"][i]["label"].get<std::string>());
  }
}

TEST_P(C3dReference, LayoutMatches) {
  const C3dFileInfo& in = take_.info;
  const Session& s = take_.session;
  EXPECT_EQ(in.file_size, ref_["file_size_bytes"].get<uint64_t>());
  EXPECT_EQ(C3dProcessorName(in.processor),
            std::string(ref_["processor_type"] == "MIPS"  ? "SGI/MIPS"
                        : ref_["processor_type"] == "DEC" ? "DEC"
                                                          : "Intel"));
  EXPECT_EQ(int(in.processor), ref_["processor_type_byte"].get<int>());
  EXPECT_EQ(in.parameter_block_count, ref_["parameter_block_count"].get<int>());
  EXPECT_EQ(in.storage == C3dStorage::kFloat ? "float" : "int", ref_["storage"].get<std::string>());
  EXPECT_EQ(in.point_scale, ref_["point_scale"].get<double>());
  EXPECT_EQ(s.point_rate_hz, ref_["point_rate"].get<double>());
  EXPECT_EQ(s.analog.rate_hz, ref_["analog_rate"].get<double>());
  EXPECT_EQ(in.points_used, ref_["n_points"].get<int>());
  EXPECT_EQ(in.analog_channels, ref_["n_analog_channels"].get<int>());
  EXPECT_EQ(in.analog_samples_per_frame, ref_["analog_samples_per_frame"].get<int>());
  EXPECT_EQ(s.frame_count(), ref_["n_frames"].get<int64_t>());
  if (ref_["point_units"].is_null()) {
    EXPECT_TRUE(in.point_units.empty());
  } else {
    EXPECT_EQ(in.point_units, ref_["point_units"].get<std::string>());
  }
  EXPECT_EQ(s.first_frame_number, ref_["header"]["first_frame"].get<int64_t>());

  // The dumps list groups by id; the reader keeps the file's order.
  std::vector<std::pair<int, std::string>> groups, expected_groups;
  for (const auto& g : in.parameters.groups) groups.emplace_back(g.id, g.name);
  for (const auto& g : ref_["parameter_groups"]) expected_groups.emplace_back(-g["id"].get<int>(), g["name"]);
  std::sort(groups.begin(), groups.end());
  std::sort(expected_groups.begin(), expected_groups.end());
  EXPECT_EQ(groups, expected_groups);
  EXPECT_EQ(s.labels, ref_["point_labels"].get<std::vector<std::string>>());
  EXPECT_EQ(in.parameters.ConcatenatedStrings("POINT", "LABELS").size(),
            ref_["point_labels_declared"].get<size_t>());
  std::vector<std::string> analog_labels;
  for (const auto& c : s.analog.channels) analog_labels.push_back(c.label);
  EXPECT_EQ(analog_labels, ref_["analog_labels"].get<std::vector<std::string>>());

  if (ref_.contains("POINT:FRAMES")) {
    const auto* p = in.parameters.Find("POINT", "FRAMES");
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(p->element_size(), ref_["POINT:FRAMES"]["bytes_per_element"].get<size_t>());
    EXPECT_EQ(double(*p->Count()), ref_["POINT:FRAMES"]["value"].get<double>());
  }
  if (ref_.contains("POINT:LONG_FRAMES")) {
    const auto* p = in.parameters.Find("POINT", "LONG_FRAMES");
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(p->element_size(), ref_["POINT:LONG_FRAMES"]["bytes_per_element"].get<size_t>());
    EXPECT_EQ(*p->Number(), ref_["POINT:LONG_FRAMES"]["value"].get<double>());
  }
  if (ref_.contains("trial")) {
    for (const char* field : {"ACTUAL_START_FIELD", "ACTUAL_END_FIELD"}) {
      const auto* p = in.parameters.Find("TRIAL", field);
      ASSERT_NE(p, nullptr) << field;
      const uint32_t v = *p->Count(0) | (*p->Count(1) << 16);
      EXPECT_EQ(v, ref_["trial"][field].get<uint32_t>()) << field;
    }
  }
  if (ref_.contains("analog_gen_scale")) {
    EXPECT_EQ(s.analog.gen_scale, ref_["analog_gen_scale"].get<double>());
    int nonzero = 0;
    for (const auto& c : s.analog.channels) nonzero += c.offset != 0.0;
    EXPECT_EQ(nonzero, ref_["analog_offsets_nonzero"].get<int>());
  }
  if (ref_.contains("manufacturer")) {
    for (const auto& [key, value] : ref_["manufacturer"].items()) {
      const auto* p = in.parameters.Find("MANUFACTURER", key);
      ASSERT_NE(p, nullptr) << key;
      EXPECT_EQ(p->Strings().at(0), value.get<std::string>()) << key;
    }
  }
}

TEST_P(C3dReference, EventsMatch) {
  const auto& events = take_.session.events;
  if (ref_.contains("parameter_events")) {
    const json& r = ref_["parameter_events"];
    ASSERT_EQ(events.size(), r.size());
    for (size_t i = 0; i < events.size(); ++i) {
      EXPECT_EQ(events[i].label, r[i]["label"].get<std::string>());
      EXPECT_EQ(events[i].context, r[i]["context"].is_null() ? "" : r[i]["context"].get<std::string>());
      EXPECT_DOUBLE_EQ(events[i].time_s, r[i]["time_s"].get<double>());
    }
  } else if (ref_["header"]["event_label_key_word150"] == "0x3039") {
    ASSERT_EQ(events.size(), ref_["header"]["event_count"].get<size_t>());
    for (size_t i = 0; i < events.size(); ++i) {
      std::string label = ref_["header"]["events"][i]["label"];
      label.erase(label.find_last_not_of(' ') + 1);
      EXPECT_EQ(events[i].label, label);
      EXPECT_EQ(events[i].time_s, ref_["header"]["events"][i]["time_s"].get<double>());
    }
  } else {
    EXPECT_TRUE(events.empty());
  }
}

TEST_P(C3dReference, SampledFramesMatch) {
  const Session& s = take_.session;
  for (const json& sample : ref_["sampled_frames"]) {
    const int64_t f = sample["frame_index"];
    SCOPED_TRACE("frame " + std::to_string(f));
    EXPECT_EQ(s.first_frame_number + f, sample["frame_number"].get<int64_t>());
    ASSERT_EQ(sample["points"].size(), s.marker_count());
    for (size_t i = 0; i < s.marker_count(); ++i) {
      const json& p = sample["points"][i];
      const MarkerPoint& m = s.At(f, i);
      if (p[0].is_null()) {
        EXPECT_FALSE(m.valid) << "point " << i;
        continue;
      }
      ASSERT_TRUE(m.valid) << "point " << i;
      EXPECT_EQ(m.position_mm.x(), p[0].get<double>());
      EXPECT_EQ(m.position_mm.y(), p[1].get<double>());
      EXPECT_EQ(m.position_mm.z(), p[2].get<double>());
      EXPECT_EQ(m.residual_mm, p[3].get<double>());
      EXPECT_EQ(m.camera_mask, p[4].get<int>());
    }
  }
}

TEST_P(C3dReference, AllSamplesHashMatch) {
  const Session& s = take_.session;
  Sha256 xyz, residual;
  int64_t invalid = 0;
  for (int64_t f = 0; f < s.frame_count(); ++f) {
    for (const MarkerPoint& m : s.Frame(f)) {
      for (int k = 0; k < 3; ++k) xyz.AddDouble(m.valid ? m.position_mm[k] : std::nan(""));
      // An invalid sample's residual is -1, except where the file flagged it present with
      // non-finite coordinates: the dumps keep the stored residual word for those.
      residual.AddDouble(m.residual_mm);
      invalid += !m.valid;
    }
  }
  EXPECT_EQ(invalid, ref_["invalid_point_samples"].get<int64_t>());
  EXPECT_EQ(s.frame_count() * int64_t(s.marker_count()), ref_["total_point_samples"].get<int64_t>());
  EXPECT_EQ(xyz.Hex(), ref_["sha256_xyz_f64le"].get<std::string>());
  EXPECT_EQ(residual.Hex(), ref_["sha256_residual_f64le"].get<std::string>());
  if (!ref_["sha256_analog_f64le"].is_null()) {
    const AnalogData& a = s.analog;
    Sha256 analog;
    for (int64_t f = 0; f < s.frame_count(); ++f) {
      for (int sub = 0; sub < a.samples_per_frame; ++sub) {
        for (size_t c = 0; c < a.channels.size(); ++c) analog.AddDouble(a.Value(f, sub, c));
      }
    }
    EXPECT_EQ(analog.Hex(), ref_["sha256_analog_f64le"].get<std::string>());
  }
}

INSTANTIATE_TEST_SUITE_P(RealFiles,
                         C3dReference,
                         ::testing::ValuesIn(mimic::testing::C3dSamples()),
                         [](const auto& p) { return mimic::testing::C3dSampleTestName(p.param); });

}  // namespace
}  // namespace mimic::capture
