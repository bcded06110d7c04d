// VMC protocol output (sh-akira's VirtualMotionCaptureProtocol, the "Marionette" side: what a VMC
// receiver such as a VRM avatar app takes in): the face's blendshapes and the head, over OSC/UDP,
// once a frame. The live pipeline calls VmcSender::Send every frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mimic/capture/udp.h"
#include "mimic/core/status.h"

namespace mimic::capture {

// The head in mimic's model frame: right-handed, +Y up, +Z out of the face, +X the subject's left,
// millimetres; relative to the reference pose.
struct VmcHeadPose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();
};

// A pose in Unity's convention, as VMC carries bones: left-handed, +Y up, metres, the avatar facing
// +Z so that its left is -X.
struct UnityPose {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

// Mirrors X: position (-x, y, z) / 1000, quaternion (qx, -qy, -qz, qw). The mirror is what turns
// the right-handed frame into the left-handed one, so a turn to the subject's left stays a turn to
// the avatar's left.
UnityPose ToUnity(const VmcHeadPose& head);
// The seven floats /VMC/Ext/Bone/Pos carries after the bone's name: position x y z, then the
// quaternion x y z w, in Unity's convention.
std::array<float, 7> HeadBoneValues(const VmcHeadPose& head);

// Sends frames to one VMC receiver. The frame's datagrams are encoded once, at Create; Send patches
// the values into them and sends them (no allocation, no formatting). Send is for one thread; the
// counters may be read from any.
class VmcSender {
 public:
  static constexpr uint16_t kDefaultPort = 39539;  // the Marionette's port in the VMC spec
  // Datagrams take at most this, so that no common path MTU fragments them (a lost fragment loses the
  // whole datagram).
  static constexpr size_t kMaxDatagramBytes = 1400;

  // `destination`: "udp://HOST:PORT"; "udp://" may be left out and the port too (39539). HOST may
  // be a name, resolved here; one that does not resolve is an error naming it. `blend_names`: every
  // name sent each frame, in this order, case-exact; none empty or given twice.
  static Result<std::unique_ptr<VmcSender>> Create(std::string_view destination,
                                                   std::vector<std::string> blend_names);

  // One frame: /VMC/Ext/Bone/Pos "Head" (the head in Unity's convention), /VMC/Ext/OK 1 3 0 1
  // (loaded, calibrated, normal mode, tracking), /VMC/Ext/T time_s (the stream's own timestamp, so
  // a client can match the VMC frame to the input frame; a float, so keep it small, e.g. seconds
  // since the stream started), /VMC/Ext/Blend/Val for each name with values[i], and
  // /VMC/Ext/Blend/Apply last. The messages go in as few bundles as fit kMaxDatagramBytes, Apply in
  // the last one. Never blocks and never fails the caller: a frame the kernel did not take whole (a
  // receiver gone, whose ICMP comes back as ECONNREFUSED; a full send buffer, EAGAIN) counts as a
  // send failure, as does a frame whose values.size() is not the names' count, which sends nothing.
  void Send(double time_s, std::span<const float> values, const VmcHeadPose& head);

  uint64_t frames_sent() const { return frames_sent_.load(std::memory_order_relaxed); }
  uint64_t send_failures() const { return send_failures_.load(std::memory_order_relaxed); }
  const std::string& destination() const { return destination_; }  // "udp://HOST:PORT"
  const std::vector<std::string>& blend_names() const { return blend_names_; }

 private:
  explicit VmcSender(UdpSocket socket) : socket_(std::move(socket)) {}

  UdpSocket socket_;  // connected to the destination
  std::string destination_;
  std::vector<std::string> blend_names_;
  std::vector<uint8_t> frame_;  // the frame's datagrams back to back
  std::vector<std::span<const uint8_t>> datagrams_;
  // Where each value goes in frame_: the head's position and rotation (x, y, z, w), the time, the
  // blendshapes.
  uint8_t* head_at_[7] = {};
  uint8_t* time_at_ = nullptr;
  std::vector<uint8_t*> blend_at_;
  std::atomic<uint64_t> frames_sent_{0}, send_failures_{0};
};

}  // namespace mimic::capture
