// `mimic replay`: a recorded take streamed as a NatNet server, the stand-in for a capture system.
#include <CLI/CLI.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>

#include "commands.h"
#include "live_command.h"
#include "mimic/app/natnet_replay.h"

namespace mimic::app {
namespace {

struct ReplayArgs {
  std::string take;
  std::string natnet = "udp://127.0.0.1:1511";
  std::string local_ip = "0.0.0.0";
  int command_port = 0;
  double speed = 1.0;
  bool loop = false;
  std::string natnet_version = "3.0";
  StreamFaults faults;
};

void OnSignal(int) { g_interrupted = true; }

}  // namespace

void AddReplayCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("replay", "Stream a recorded C3D take as a NatNet server would");
  static ReplayArgs args;
  cmd->add_option("TAKE", args.take, "The take (C3D)")->required()->check(CLI::ExistingFile);
  cmd->add_option(
         "--natnet", args.natnet, "Where frames go: udp://HOST:PORT (an address or a multicast group)")
      ->capture_default_str();
  cmd->add_option("--interface", args.local_ip, "Local address to send from and answer commands on")
      ->capture_default_str();
  cmd->add_option("--command-port", args.command_port, "Port clients connect to (0: the data port - 1)");
  cmd->add_option("--speed", args.speed, "Playback speed: 1 real time, 0 as fast as possible")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--loop", args.loop, "Start over at the end, frame numbers counting on");
  cmd->add_option("--natnet-version", args.natnet_version, "Bitstream: 2.9, 3.0, 3.1, 4.0, 4.1")
      ->capture_default_str();
  cmd->add_option("--loss", args.faults.loss, "Chance a frame is not sent (testing receivers)");
  cmd->add_option("--duplicate", args.faults.duplicate, "Chance a frame is sent twice");
  cmd->add_option("--reorder", args.faults.reorder, "Chance a frame is sent after the next one");
  cmd->add_option("--truncate", args.faults.truncate, "Chance a frame is cut short");
  cmd->add_option("--garbage", args.faults.garbage, "Chance a datagram of random bytes is sent too");
  cmd->add_option("--seed", args.faults.seed, "Seed of the faults")->capture_default_str();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic replay", exit_code);
    NatNetReplayOptions options;
    auto destination = capture::UdpEndpoint::Parse(args.natnet);
    if (!destination.ok()) return fail(destination.status());
    options.server.destination = *destination;
    options.server.local_ip = args.local_ip;
    if (args.command_port < 0 || args.command_port > 65535)
      return fail(InvalidArgument("--command-port: 0 to 65535"));
    options.server.command_port = uint16_t(args.command_port);
    auto version = natnet::ParseVersion(args.natnet_version);
    if (!version.ok()) return fail(version.status());
    options.server.version = *version;
    options.speed = args.speed;
    options.loop = args.loop;
    options.faults = args.faults;
    g_interrupted = false;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    std::printf("mimic replay: %s to %s as NatNet %s\n",
                args.take.c_str(),
                destination->ToString().c_str(),
                version->ToString().c_str());
    std::fflush(stdout);
    auto last = std::chrono::steady_clock::now();
    auto counts = ReplayToNatNet(args.take, options, g_interrupted, [&](const NatNetReplayCounts& c) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last < std::chrono::seconds(1)) return;
      last = now;
      std::printf("replay  frames %lld  datagrams %lld  send errors %lld\n",
                  (long long)c.frames,
                  (long long)c.datagrams,
                  (long long)c.send_errors);
      std::fflush(stdout);
    });
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    if (!counts.ok()) return fail(counts.status());
    std::printf(
        "replayed %lld frames in %lld datagrams (lost %lld, duplicated %lld, reordered %lld, truncated %lld, "
        "garbage %lld, send errors %lld)\n",
        (long long)counts->frames,
        (long long)counts->datagrams,
        (long long)counts->lost,
        (long long)counts->duplicated,
        (long long)counts->reordered,
        (long long)counts->truncated,
        (long long)counts->garbage,
        (long long)counts->send_errors);
  });
}

}  // namespace mimic::app
