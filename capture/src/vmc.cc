#include "mimic/capture/vmc.h"

#include <string>
#include <unordered_map>
#include <utility>

#include "mimic/capture/osc.h"

namespace mimic::capture {
namespace {

constexpr std::string_view kBonePos = "/VMC/Ext/Bone/Pos";
constexpr std::string_view kAvailable = "/VMC/Ext/OK";
constexpr std::string_view kTime = "/VMC/Ext/T";
constexpr std::string_view kBlendVal = "/VMC/Ext/Blend/Val";
constexpr std::string_view kBlendApply = "/VMC/Ext/Blend/Apply";
constexpr size_t kBundleHeaderBytes = 16;  // "#bundle", its NUL and the time tag

// /VMC/Ext/OK: model loaded, calibration state Calibrated, calibration mode normal, tracking. mimic
// has no calibration step that a receiver could wait for: its face is ready from the first frame.
constexpr int32_t kAvailableArgs[4] = {1, 3, 0, 1};

Status WithPrefix(const Status& status, const std::string& prefix) {
  return Status(status.code(), prefix + status.message());
}

Result<UdpEndpoint> ParseDestination(std::string_view destination) {
  std::string_view rest = destination;
  if (rest.starts_with("udp://")) rest.remove_prefix(6);
  UdpEndpoint endpoint;
  if (rest.find(':') == std::string_view::npos) {
    endpoint = {std::string(rest), VmcSender::kDefaultPort};
  } else {
    auto parsed = UdpEndpoint::Parse(destination);
    if (!parsed.ok()) return WithPrefix(parsed.status(), "vmc: ");
    endpoint = std::move(*parsed);
  }
  if (endpoint.host.empty()) {
    return InvalidArgument("vmc: '" + std::string(destination) + "': expected udp://HOST[:PORT]");
  }
  if (endpoint.port == 0) {
    return InvalidArgument("vmc: '" + std::string(destination) + "': the port must not be 0");
  }
  return endpoint;
}

Status CheckNames(const std::vector<std::string>& names) {
  std::unordered_map<std::string_view, size_t> seen;
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string& name = names[i];
    const std::string which =
        "vmc: blend name " + std::to_string(i + 1) + " of " + std::to_string(names.size());
    if (name.empty()) return InvalidArgument(which + " is empty");
    if (name.find('\0') != std::string::npos) return InvalidArgument(which + " contains a NUL");
    const auto [it, inserted] = seen.emplace(name, i);
    if (!inserted) {
      return InvalidArgument(which + " ('" + name + "') repeats name " + std::to_string(it->second + 1));
    }
  }
  return Status::Ok();
}

// Lays the frame's messages out in bundles of at most kMaxDatagramBytes, recording the offset of
// every value that Send patches.
class FrameLayout {
 public:
  explicit FrameLayout(std::vector<uint8_t>* frame) : frame_(*frame), writer_(frame) {
    writer_.BeginBundle();
  }

  // Appends the message `write` writes; when it makes the bundle too long, takes it back and writes
  // it again at the start of a new bundle. `write` records its offsets afresh each time.
  template <typename Write>
  bool Add(Write write) {
    const size_t before = frame_.size();
    write(writer_);
    if (frame_.size() - bundle_begins_.back() <= VmcSender::kMaxDatagramBytes) return true;
    if (before == bundle_begins_.back() + kBundleHeaderBytes) return false;  // too long even alone
    frame_.resize(before);
    writer_.EndBundle();
    bundle_begins_.push_back(before);
    writer_.BeginBundle();
    write(writer_);
    return frame_.size() - before <= VmcSender::kMaxDatagramBytes;
  }

  // The datagrams, once the frame is complete (frame_ no longer moves).
  std::vector<std::span<const uint8_t>> Finish() {
    writer_.EndBundle();
    std::vector<std::span<const uint8_t>> datagrams;
    for (size_t i = 0; i < bundle_begins_.size(); ++i) {
      const size_t end = i + 1 < bundle_begins_.size() ? bundle_begins_[i + 1] : frame_.size();
      datagrams.emplace_back(frame_.data() + bundle_begins_[i], end - bundle_begins_[i]);
    }
    return datagrams;
  }

 private:
  std::vector<uint8_t>& frame_;
  osc::Writer writer_;
  std::vector<size_t> bundle_begins_{0};
};

}  // namespace

UnityPose ToUnity(const VmcHeadPose& head) {
  const Eigen::Quaterniond& q = head.rotation;
  UnityPose out;
  out.position_m =
      Eigen::Vector3d(-head.translation_mm.x(), head.translation_mm.y(), head.translation_mm.z()) / 1000.0;
  out.rotation = Eigen::Quaterniond(q.w(), q.x(), -q.y(), -q.z());
  return out;
}

std::array<float, 7> HeadBoneValues(const VmcHeadPose& head) {
  const UnityPose pose = ToUnity(head);
  return {float(pose.position_m.x()),
          float(pose.position_m.y()),
          float(pose.position_m.z()),
          float(pose.rotation.x()),
          float(pose.rotation.y()),
          float(pose.rotation.z()),
          float(pose.rotation.w())};
}

Result<std::unique_ptr<VmcSender>> VmcSender::Create(std::string_view destination,
                                                     std::vector<std::string> blend_names) {
  auto endpoint = ParseDestination(destination);
  if (!endpoint.ok()) return endpoint.status();
  MIMIC_RETURN_IF_ERROR(CheckNames(blend_names));
  const std::string where = "vmc: " + endpoint->ToString() + ": ";
  auto address = ResolveEndpoint(*endpoint);
  if (!address.ok()) return WithPrefix(address.status(), where);
  UdpSocketOptions options;
  options.receive_buffer_bytes = 0;  // it only sends
  options.reuse_address = false;
  auto socket = UdpSocket::Bind("0.0.0.0", 0, options);
  if (!socket.ok()) return WithPrefix(socket.status(), where);
  MIMIC_RETURN_IF_ERROR(WithPrefix(socket->Connect(*address), where));

  std::unique_ptr<VmcSender> sender(new VmcSender(std::move(socket.value())));
  sender->destination_ = endpoint->ToString();
  sender->blend_names_ = std::move(blend_names);
  const size_t blend_count = sender->blend_names_.size();

  // Offsets while the frame grows; pointers once it is done.
  size_t head_at[7] = {}, time_at = 0;
  std::vector<size_t> blend_at(blend_count);
  FrameLayout layout(&sender->frame_);
  // The fixed messages take under 200 bytes together: they always fit.
  layout.Add([&](osc::Writer& w) {
    w.BeginMessage(kBonePos, "sfffffff");
    w.String("Head");
    for (int i = 0; i < 7; ++i) head_at[i] = w.Float32(i == 6 ? 1.0f : 0.0f);
    w.EndMessage();
  });
  layout.Add([&](osc::Writer& w) {
    w.BeginMessage(kAvailable, "iiii");
    for (int32_t value : kAvailableArgs) w.Int32(value);
    w.EndMessage();
  });
  layout.Add([&](osc::Writer& w) {
    w.BeginMessage(kTime, "f");
    time_at = w.Float32(0.0f);
    w.EndMessage();
  });
  for (size_t i = 0; i < blend_count; ++i) {
    const bool blend_fits = layout.Add([&](osc::Writer& w) {
      w.BeginMessage(kBlendVal, "sf");
      w.String(sender->blend_names_[i]);
      blend_at[i] = w.Float32(0.0f);
      w.EndMessage();
    });
    if (!blend_fits) {
      return InvalidArgument("vmc: blend name " + std::to_string(i + 1) + " (" +
                             std::to_string(sender->blend_names_[i].size()) +
                             " characters) makes a message " + "longer than a datagram of " +
                             std::to_string(kMaxDatagramBytes) + " bytes holds");
    }
  }
  layout.Add([&](osc::Writer& w) {
    w.BeginMessage(kBlendApply, "");
    w.EndMessage();
  });
  sender->datagrams_ = layout.Finish();

  uint8_t* base = sender->frame_.data();
  for (int i = 0; i < 7; ++i) sender->head_at_[i] = base + head_at[i];
  sender->time_at_ = base + time_at;
  sender->blend_at_.resize(blend_count);
  for (size_t i = 0; i < blend_count; ++i) sender->blend_at_[i] = base + blend_at[i];
  return sender;
}

void VmcSender::Send(double time_s, std::span<const float> values, const VmcHeadPose& head) {
  if (values.size() != blend_at_.size()) {
    send_failures_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::array<float, 7> head_values = HeadBoneValues(head);
  for (size_t i = 0; i < 7; ++i) osc::StoreFloat32(head_at_[i], head_values[i]);
  osc::StoreFloat32(time_at_, float(time_s));
  for (size_t i = 0; i < values.size(); ++i) osc::StoreFloat32(blend_at_[i], values[i]);
  // Every datagram is tried: the receiver still gets the rest of a frame one of them missed.
  bool whole = true;
  for (const std::span<const uint8_t> datagram : datagrams_) whole &= socket_.TrySend(datagram) == 0;
  (whole ? frames_sent_ : send_failures_).fetch_add(1, std::memory_order_relaxed);
}

}  // namespace mimic::capture
