// The `mimic` command line, run as a user runs it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mimic/capture/c3d_reader.h"
#include "support/temp_dir.h"
#include "support/test_data.h"

namespace {

struct CliRun {
  int exit_code;
  std::string output;  // stdout and stderr
};

// Single-quotes each word for the shell, so paths with spaces survive.
std::string Quote(const std::string& word) {
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

CliRun Mimic(const std::vector<std::string>& args) {
  std::string command = Quote(MIMIC_BINARY);
  for (const auto& a : args) command += " " + Quote(a);
  command += " 2>&1";
  CliRun run{-1, {}};
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return run;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, pipe)) run.output.append(buf, n);
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

std::string Sample(const std::string& name) {
  return (mimic::testing::TestDataDir() / "c3d" / (name + ".c3d")).string();
}

TEST(MimicCli, InfoJsonSummarisesTheTake) {
  const CliRun run = Mimic({"info", "--json", Sample("amass_Eb015pi")});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto s = nlohmann::json::parse(run.output);
  EXPECT_EQ(s["frames"], 450);
  EXPECT_EQ(s["points"], 26);
  EXPECT_EQ(s["processor"], "Intel");
  EXPECT_EQ(s["storage"], "integer");
  EXPECT_EQ(s["analog"]["channels"], 16);
  EXPECT_EQ(s["events"].size(), 3u);
  EXPECT_EQ(s["markers"][3]["label"], "LFT1");
  EXPECT_EQ(s["markers"][3]["gaps"], 2);
}

TEST(MimicCli, InfoNamesATruncatedFile) {
  mimic::testing::TempDir dir;
  std::ifstream in(Sample("amass_Eb015pr"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  auto cut = [&](const std::string& name, size_t length) {
    std::ofstream out(dir / name, std::ios::binary);
    out.write(bytes.data(), long(length));
    return (dir / name).string();
  };
  // Inside the header: nothing to read, an error naming the file.
  const CliRun header = Mimic({"info", cut("header.c3d", 300)});
  EXPECT_NE(header.exit_code, 0);
  EXPECT_NE(header.output.find("header.c3d"), std::string::npos) << header.output;
  // Inside the data: the complete frames, and a warning saying where the file ends.
  const CliRun data = Mimic({"info", "--json", cut("data.c3d", 100000)});
  ASSERT_EQ(data.exit_code, 0) << data.output;
  const auto s = nlohmann::json::parse(data.output);
  EXPECT_EQ(s["frames_declared"], 450);
  EXPECT_LT(s["frames"].get<int>(), 450);
  EXPECT_NE(s["warnings"].dump().find("truncated"), std::string::npos) << s["warnings"].dump();
}

TEST(MimicCli, ConvertWritesEachFormat) {
  mimic::testing::TempDir dir;
  for (const char* ext : {"c3d", "trc", "csv"}) {
    const auto out = dir / (std::string("walk.") + ext);
    const CliRun run = Mimic({"convert", Sample("motionanalysis_cortex_Walk1"), out.string()});
    ASSERT_EQ(run.exit_code, 0) << run.output;
    EXPECT_GT(std::filesystem::file_size(out), 10000u) << ext;
  }
  auto back = mimic::capture::ReadC3d(dir / "walk.c3d");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->session.frame_count(), 151);
  EXPECT_EQ(back->session.events.size(), 8u);
  const CliRun bad = Mimic({"convert", Sample("motionanalysis_cortex_Walk1"), (dir / "walk.xyz").string()});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("unknown output format"), std::string::npos);
}

TEST(MimicCli, DemoReplaysAndRecordsTheBundledTake) {
  mimic::testing::TempDir dir;
  const CliRun run = Mimic({"demo", "--speed", "0", "--out", dir.path().string()});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("replayed 3000 frames"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("dropped 0"), std::string::npos) << run.output;
  int takes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    auto take = mimic::capture::ReadC3d(entry.path());
    ASSERT_TRUE(take.ok()) << take.status().ToString();
    EXPECT_EQ(take->session.frame_count(), 3000);
    ++takes;
  }
  EXPECT_EQ(takes, 1);
}

TEST(MimicCli, HelpListsTheCommands) {
  const CliRun run = Mimic({"--help"});
  EXPECT_EQ(run.exit_code, 0);
  for (const char* cmd : {"info", "convert", "demo"}) EXPECT_NE(run.output.find(cmd), std::string::npos);
  EXPECT_NE(Mimic({"no-such-command"}).exit_code, 0);
}

}  // namespace
