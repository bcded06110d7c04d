#include "mimic/capture/c3d_writer.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <fstream>

#include "mimic/capture/c3d_reader.h"
#include "support/sample_files.h"
#include "support/temp_dir.h"

namespace mimic::capture {
namespace {

using mimic::testing::C3dSample;
using mimic::testing::TempDir;

class C3dRoundTrip : public ::testing::TestWithParam<C3dSample> {};

// Every sample file survives read -> write -> read: points bit-exact for float sources (within
// float rounding for integer ones), residuals, camera masks, analog values and events kept.
TEST_P(C3dRoundTrip, KeepsPointsAnalogAndEvents) {
  MIMIC_SKIP_IF_ABSENT(GetParam());
  const auto source = mimic::testing::C3dSampleFolder(GetParam()) / (GetParam().name + ".c3d");
  auto original = ReadC3d(source);
  ASSERT_TRUE(original.ok()) << original.status().ToString();
  const Session& a = original->session;

  TempDir dir;
  C3dWriteOptions options;
  options.point_scale = std::fabs(original->info.point_scale);
  if (options.point_scale == 0.0) options.point_scale = 0.1;
  options.carry_parameters = &original->info.parameters;
  const Status written = WriteC3d(dir / "out.c3d", a, options);
  ASSERT_TRUE(written.ok()) << written.ToString();
  auto copy = ReadC3d(dir / "out.c3d");
  ASSERT_TRUE(copy.ok()) << copy.status().ToString();
  const Session& b = copy->session;
  EXPECT_EQ(copy->info.storage, C3dStorage::kFloat);
  EXPECT_EQ(copy->info.processor, C3dProcessor::kIntel);

  EXPECT_EQ(b.labels, a.labels);
  EXPECT_EQ(b.point_rate_hz, double(float(a.point_rate_hz)));
  EXPECT_EQ(b.first_frame_number, a.first_frame_number);
  ASSERT_EQ(b.frame_count(), a.frame_count());
  const bool float_source = original->info.storage == C3dStorage::kFloat;
  int64_t mismatches = 0;
  for (int64_t f = 0; f < a.frame_count(); ++f) {
    for (size_t i = 0; i < a.marker_count(); ++i) {
      const MarkerPoint& p = a.At(f, i);
      const MarkerPoint& q = b.At(f, i);
      if (p.valid != q.valid) {
        ++mismatches;
        continue;
      }
      if (!p.valid) continue;
      for (int k = 0; k < 3; ++k) {
        const double tolerance = float_source ? 0.0 : std::fabs(p.position_mm[k]) * 1.2e-7;
        mismatches += std::fabs(p.position_mm[k] - q.position_mm[k]) > tolerance;
      }
      mismatches += p.residual_mm != q.residual_mm || p.camera_mask != q.camera_mask;
    }
  }
  EXPECT_EQ(mismatches, 0);

  ASSERT_EQ(b.analog.channels.size(), a.analog.channels.size());
  EXPECT_EQ(b.analog.samples_per_frame, a.analog.samples_per_frame);
  int64_t analog_mismatches = 0;
  for (int64_t f = 0; f < a.frame_count(); ++f) {
    for (int s = 0; s < a.analog.samples_per_frame; ++s) {
      for (size_t c = 0; c < a.analog.channels.size(); ++c) {
        analog_mismatches += a.analog.Value(f, s, c) != b.analog.Value(f, s, c);
      }
    }
  }
  EXPECT_EQ(analog_mismatches, 0);
  for (size_t c = 0; c < a.analog.channels.size(); ++c) {
    EXPECT_EQ(b.analog.channels[c].label, a.analog.channels[c].label);
  }

  ASSERT_EQ(b.events.size(), a.events.size());
  for (size_t i = 0; i < a.events.size(); ++i) {
    EXPECT_EQ(b.events[i].label, a.events[i].label);
    EXPECT_EQ(b.events[i].context, a.events[i].context);
    EXPECT_NEAR(b.events[i].time_s, a.events[i].time_s, 1e-5);
  }
  // Groups the writer does not own come through (force plates, subjects).
  for (const auto& g : original->info.parameters.groups) {
    if (g.name == "EVENT" || g.name == "MANUFACTURER") continue;
    EXPECT_NE(copy->info.parameters.FindGroup(g.name), nullptr) << g.name;
  }
  EXPECT_EQ(copy->info.parameters.Find("MANUFACTURER", "COMPANY")->Strings().at(0), "mimic");
}

INSTANTIATE_TEST_SUITE_P(RealFiles,
                         C3dRoundTrip,
                         ::testing::ValuesIn(mimic::testing::C3dSamples()),
                         [](const auto& p) { return mimic::testing::C3dSampleTestName(p.param); });

// A take whose marker i in frame f sits at (f, i, f + i) so any frame can be checked alone.
Session Layout(size_t markers, double rate_hz) {
  Session s;
  s.point_rate_hz = rate_hz;
  for (size_t i = 0; i < markers; ++i) s.labels.push_back("M" + std::to_string(i));
  return s;
}

LabeledFrame PatternFrame(int64_t number, size_t markers) {
  LabeledFrame f;
  f.frame_number = number;
  for (size_t i = 0; i < markers; ++i) {
    f.markers.push_back(MarkerPoint::Measured({double(number), double(i), double(number + int64_t(i))}, 0.5));
  }
  return f;
}

void ExpectPattern(const Session& s, int64_t frame) {
  const int64_t number = s.first_frame_number + frame;
  for (size_t i = 0; i < s.marker_count(); ++i) {
    const MarkerPoint& m = s.At(frame, i);
    ASSERT_TRUE(m.valid) << "frame " << frame << " marker " << i;
    EXPECT_EQ(m.position_mm, Eigen::Vector3d(double(number), double(i), double(number + int64_t(i))));
  }
}

TEST(C3dStreamWriter, CutOffFileOpensWithEveryFlushedFrame) {
  TempDir dir;
  C3dWriteOptions options;
  options.flush_interval_s = 1.0;
  auto writer = C3dStreamWriter::Create(dir / "take.c3d", Layout(5, 100.0), options);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  for (int64_t f = 1; f <= 250; ++f) ASSERT_TRUE(writer->Append(PatternFrame(f, 5)).ok());
  EXPECT_EQ(writer->frames_durable(), 200);
  // What is on disk now is what survives kill -9: the 50 unflushed frames are in user memory.
  std::filesystem::copy_file(writer->partial_path(), dir / "crashed.c3d");
  auto crashed = ReadC3d(dir / "crashed.c3d");
  ASSERT_TRUE(crashed.ok()) << crashed.status().ToString();
  ASSERT_EQ(crashed->session.frame_count(), 200);
  EXPECT_EQ(crashed->session.first_frame_number, 1);
  for (int64_t f = 0; f < 200; f += 37) ExpectPattern(crashed->session, f);

  // Cut anywhere in the data: every complete frame still reads, with a warning, never an error.
  const auto bytes = std::filesystem::file_size(dir / "crashed.c3d");
  const uint64_t data = crashed->info.data_offset;
  for (uint64_t cut = data; cut <= bytes; cut += 997) {
    std::filesystem::copy_file(
        dir / "crashed.c3d", dir / "cut.c3d", std::filesystem::copy_options::overwrite_existing);
    std::filesystem::resize_file(dir / "cut.c3d", cut);
    auto cut_take = ReadC3d(dir / "cut.c3d");
    ASSERT_TRUE(cut_take.ok()) << cut << ": " << cut_take.status().ToString();
    EXPECT_EQ(cut_take->session.frame_count(), int64_t((cut - data) / crashed->info.frame_bytes));
  }
  ASSERT_TRUE(writer->Close().ok());
  auto closed = ReadC3d(dir / "take.c3d");
  ASSERT_TRUE(closed.ok());
  EXPECT_EQ(closed->session.frame_count(), 250);
  EXPECT_FALSE(std::filesystem::exists(dir / "take.c3d.partial"));
  EXPECT_EQ(std::filesystem::file_size(dir / "take.c3d") % 512, 0u);
}

TEST(C3dStreamWriter, SurvivesKillNine) {
  TempDir dir;
  const auto path = dir / "take.c3d";
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    C3dWriteOptions options;
    options.flush_interval_s = 0.05;
    auto writer = C3dStreamWriter::Create(path, Layout(20, 120.0), options);
    if (!writer.ok()) ::_exit(2);
    for (int64_t f = 1;; ++f) {
      if (!writer->Append(PatternFrame(f, 20)).ok()) ::_exit(3);
      if (f % 6 == 0) ::usleep(1000);
    }
  }
  // Wait until a few flushes have landed, then kill without warning.
  for (int i = 0; i < 500; ++i) {
    ::usleep(10000);
    std::error_code ec;
    const auto size = std::filesystem::file_size(dir / "take.c3d.partial", ec);
    if (!ec && size > 200000) break;
  }
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the writer exited on its own with " << WEXITSTATUS(status);
  auto take = ReadC3d(dir / "take.c3d.partial");
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  EXPECT_GT(take->session.frame_count(), 0);
  for (int64_t f = 0; f < take->session.frame_count(); ++f) ExpectPattern(take->session, f);
}

TEST(C3dStreamWriter, LongTakeUsesLongFramesAndTrial) {
  TempDir dir;
  C3dWriteOptions options;
  options.sync_each_flush = false;
  auto writer = C3dStreamWriter::Create(dir / "long.c3d", Layout(2, 120.0), options);
  ASSERT_TRUE(writer.ok());
  const int64_t first = 100000;  // past what header word 4 holds
  for (int64_t f = 0; f < 70000; ++f) ASSERT_TRUE(writer->Append(PatternFrame(first + f, 2)).ok());
  ASSERT_TRUE(writer->Close().ok());
  auto take = ReadC3d(dir / "long.c3d");
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  EXPECT_EQ(take->session.frame_count(), 70000);
  EXPECT_EQ(take->session.first_frame_number, first);
  EXPECT_EQ(*take->info.parameters.Find("POINT", "FRAMES")->Count(), 65535u);
  EXPECT_EQ(take->info.header.last_frame, 65535);
  ExpectPattern(take->session, 0);
  ExpectPattern(take->session, 69999);
}

TEST(C3dStreamWriter, FillsDroppedFramesWithMissingSamples) {
  TempDir dir;
  auto writer = C3dStreamWriter::Create(dir / "gap.c3d", Layout(3, 120.0));
  ASSERT_TRUE(writer.ok());
  for (int64_t f : {10, 11, 14}) ASSERT_TRUE(writer->Append(PatternFrame(f, 3)).ok());
  EXPECT_FALSE(writer->Append(PatternFrame(12, 3)).ok()) << "frames must not go back in time";
  ASSERT_TRUE(writer->Close().ok());
  auto take = ReadC3d(dir / "gap.c3d");
  ASSERT_TRUE(take.ok());
  ASSERT_EQ(take->session.frame_count(), 5);
  EXPECT_EQ(take->session.first_frame_number, 10);
  ExpectPattern(take->session, 1);
  EXPECT_FALSE(take->session.At(2, 0).valid);
  EXPECT_FALSE(take->session.At(3, 2).valid);
  ExpectPattern(take->session, 4);
}

TEST(C3dStreamWriter, NeverOverwritesATake) {
  TempDir dir;
  { std::ofstream(dir / "take.c3d") << "precious"; }
  auto writer = C3dStreamWriter::Create(dir / "take.c3d", Layout(1, 120.0));
  ASSERT_FALSE(writer.ok());
  EXPECT_NE(writer.status().message().find("never overwrites"), std::string::npos);
  { std::ofstream(dir / "other.c3d.partial") << "leftover"; }
  EXPECT_FALSE(C3dStreamWriter::Create(dir / "other.c3d", Layout(1, 120.0)).ok());
  std::ifstream in(dir / "other.c3d.partial");
  std::string kept;
  in >> kept;
  EXPECT_EQ(kept, "leftover");
}

TEST(C3dStreamWriter, KeepsEventsAddedWhileRecording) {
  TempDir dir;
  auto writer = C3dStreamWriter::Create(dir / "events.c3d", Layout(2, 100.0));
  ASSERT_TRUE(writer.ok());
  for (int64_t f = 1; f <= 300; ++f) ASSERT_TRUE(writer->Append(PatternFrame(f, 2)).ok());
  writer->AddEvent({"Blink", "General", "operator mark", 1.25});
  writer->AddEvent({"Smile", "Left", "", 61.5});
  const Status closed = writer->Close();
  ASSERT_TRUE(closed.ok()) << closed.ToString();
  auto take = ReadC3d(dir / "events.c3d");
  ASSERT_TRUE(take.ok());
  ASSERT_EQ(take->session.events.size(), 2u);
  EXPECT_EQ(take->session.events[1].label, "Smile");
  EXPECT_EQ(take->session.events[1].context, "Left");
  EXPECT_DOUBLE_EQ(take->session.events[1].time_s, 61.5);
  ASSERT_EQ(take->info.header.events.size(), 2u);
  EXPECT_EQ(take->info.header.events[0].label, "Blin");
  EXPECT_EQ(take->session.frame_count(), 300);
}

TEST(C3dStreamWriter, NumbersFromFrameZero) {
  TempDir dir;
  auto writer = C3dStreamWriter::Create(dir / "zero.c3d", Layout(2, 120.0));
  ASSERT_TRUE(writer.ok());
  for (int64_t f = 0; f < 3; ++f) ASSERT_TRUE(writer->Append(PatternFrame(f, 2)).ok());
  ASSERT_TRUE(writer->Close().ok());
  auto take = ReadC3d(dir / "zero.c3d");
  ASSERT_TRUE(take.ok());
  EXPECT_EQ(take->session.first_frame_number, 0);
  ASSERT_EQ(take->session.frame_count(), 3);
  ExpectPattern(take->session, 2);
}

TEST(C3dStreamWriter, NeverMakesUpAnalogSamples) {
  TempDir dir;
  Session layout = Layout(1, 100.0);
  layout.analog.rate_hz = 1000.0;
  layout.analog.samples_per_frame = 10;
  layout.analog.channels.resize(2);
  auto writer = C3dStreamWriter::Create(dir / "analog.c3d", layout);
  ASSERT_TRUE(writer.ok());
  const Status missing = writer->Append(PatternFrame(1, 1));
  EXPECT_EQ(missing.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.message().find("expects 20"), std::string::npos) << missing.message();
  const std::vector<float> samples(20, 0.5f);
  EXPECT_TRUE(writer->Append(PatternFrame(1, 1), samples).ok());
  ASSERT_TRUE(writer->Close().ok());
}

// A disk that fills mid-take: the writer stops, says why, and keeps what was durable in the
// .partial instead of renaming a damaged take into place.
TEST(C3dStreamWriter, StopsAndKeepsThePartialAfterAWriteError) {
  TempDir dir;
  const auto path = dir / "full.c3d";
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::signal(SIGXFSZ, SIG_IGN);  // writes past the limit fail with EFBIG instead of killing
    rlimit limit{200000, 200000};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    C3dWriteOptions options;
    options.flush_interval_s = 0.1;
    auto writer = C3dStreamWriter::Create(path, Layout(20, 100.0), options);
    if (!writer.ok()) ::_exit(2);
    int64_t f = 1;
    while (writer->Append(PatternFrame(f, 20)).ok()) ++f;
    if (writer->error().ok()) ::_exit(3);
    // Space comes back; the writer still refuses, so no frame lands out of place.
    limit = {RLIM_INFINITY, RLIM_INFINITY};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    if (writer->Append(PatternFrame(f + 1, 20)).code() != StatusCode::kFailedPrecondition) ::_exit(4);
    if (writer->Close().ok()) ::_exit(5);
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  EXPECT_FALSE(std::filesystem::exists(path));
  auto take = ReadC3d(dir / "full.c3d.partial");
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  EXPECT_GT(take->session.frame_count(), 0);
  for (int64_t f = 0; f < take->session.frame_count(); ++f) ExpectPattern(take->session, f);
}

TEST(C3dStreamWriter, SaysWhenEventsDoNotFit) {
  TempDir dir;
  auto writer = C3dStreamWriter::Create(dir / "many-events.c3d", Layout(2, 100.0));
  ASSERT_TRUE(writer.ok());
  for (int64_t f = 1; f <= 10; ++f) ASSERT_TRUE(writer->Append(PatternFrame(f, 2)).ok());
  for (int i = 0; i < 300; ++i) writer->AddEvent({"E" + std::to_string(i), "General", "", 0.01 * i});
  const Status closed = writer->Close();
  EXPECT_FALSE(closed.ok());
  EXPECT_NE(closed.message().find("take saved"), std::string::npos) << closed.message();
  auto take = ReadC3d(dir / "many-events.c3d");
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  EXPECT_EQ(take->session.frame_count(), 10);
  EXPECT_FALSE(take->session.events.empty());
  EXPECT_LE(take->session.events.size(), 255u);
}

TEST(WriteC3d, CarriesGroupsWhateverTheirCase) {
  auto source = ReadC3d(mimic::testing::TestDataDir() / "c3d" / "naturalpoint_Facial-Sing.c3d");
  ASSERT_TRUE(source.ok());
  C3dParameters params = source->info.parameters;
  for (auto& g : params.groups) {
    if (g.name == "POINT") g.name = "Point";
  }
  TempDir dir;
  C3dWriteOptions options;
  options.carry_parameters = &params;
  const Status written = WriteC3d(dir / "case.c3d", source->session, options);
  ASSERT_TRUE(written.ok()) << written.ToString();
  auto copy = ReadC3d(dir / "case.c3d");
  ASSERT_TRUE(copy.ok());
  EXPECT_EQ(copy->session.frame_count(), 3000);
}

TEST(WriteC3d, LabelsPast255GoToLabels2) {
  TempDir dir;
  Session s = Layout(300, 120.0);
  s.ResizeFrames(4);
  for (int64_t f = 0; f < 4; ++f) {
    for (size_t i = 0; i < 300; ++i) s.At(f, i) = MarkerPoint::Measured({double(f), double(i), 1.0});
  }
  ASSERT_TRUE(WriteC3d(dir / "many.c3d", s).ok());
  auto take = ReadC3d(dir / "many.c3d");
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  EXPECT_EQ(take->session.labels, s.labels);
  EXPECT_NE(take->info.parameters.Find("POINT", "LABELS2"), nullptr);
  EXPECT_EQ(take->info.parameters.Find("POINT", "LABELS")->Strings().size(), 255u);
  EXPECT_EQ(take->session.At(3, 299).position_mm, Eigen::Vector3d(3.0, 299.0, 1.0));
}

TEST(WriteC3d, RejectsAnInconsistentSession) {
  TempDir dir;
  Session s = Layout(2, 0.0);
  const Status st = WriteC3d(dir / "bad.c3d", s);
  EXPECT_FALSE(st.ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.c3d"));
}

}  // namespace
}  // namespace mimic::capture
