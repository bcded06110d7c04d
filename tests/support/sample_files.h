// The real C3D sample files the capture tests run over.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "support/test_data.h"

namespace mimic::testing {

struct C3dSample {
  std::string name;
  bool external;  // GPL-licensed: read from the shared folder, never shipped in the repository
};

inline const std::vector<C3dSample>& C3dSamples() {
  static const std::vector<C3dSample> kSamples = {
      {"amass_Eb015pi", false},
      {"amass_Eb015pr", false},
      {"amass_Eb015si", false},
      {"amass_Eb015sr", false},
      {"amass_Eb015vi", false},
      {"amass_Eb015vr", false},
      {"art_ART-Human_2persons_integer", false},
      {"codamotion_gaitwands_20150204", false},
      {"mls_TESTDPI", false},
      {"motionanalysis_cortex_Walk1", false},
      {"naturalpoint_Facial-Sing", false},
      {"qualisys_Standing_Hybrid_1", false},
      {"simi_giant", false},
      {"vicon_nexus_bigparlove", false},
      {"vicon_nexus_pyCGM2_Walking01", false},
      {"vicon_nexus_Vicon", true},
      {"qualisys_qtm_Qualisys", true},
      {"bts_BTS", true},
      {"ndi_optotrak_Optotrak", true},
  };
  return kSamples;
}

// Empty when the sample is external and the shared folder is absent.
inline std::filesystem::path C3dSampleFolder(const C3dSample& s) {
  return s.external ? SharedC3dDir() : TestDataDir() / "c3d";
}

inline void PrintTo(const C3dSample& s, std::ostream* os) { *os << s.name; }

inline std::string C3dSampleTestName(const C3dSample& s) {
  std::string n = s.name;
  for (char& c : n) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return n;
}

#define MIMIC_SKIP_IF_ABSENT(sample)                                             \
  if (::mimic::testing::C3dSampleFolder(sample).empty())                         \
  GTEST_SKIP() << (sample).name                                                  \
               << " is GPL-licensed test data kept outside the repository; set " \
                  "MIMIC_SHARED_C3D_DIR to the folder that holds it"

}  // namespace mimic::testing
