// The sync box through the real libusb code (SystemUsbTransport), against a device umockdev
// emulates: sysfs entries and descriptors for libusb to enumerate, and an ioctl handler that plays
// the box on usbdevfs (control requests answered and recorded, interrupt URBs filled with the
// pulses the test queues). Runs under umockdev-wrapper (LD_PRELOAD), unprivileged, without
// kernel modules.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

#include "mimic/capture/sync_box.h"

namespace mimic::capture {
namespace {

using ::testing::HasSubstr;

constexpr uint8_t kGetDescriptor = 6;

// Device 1209:0001, strings 1-3, one configuration: interface 0 of class 0xff with interrupt IN
// endpoint 0x81 of 16 bytes.
constexpr const char* kDescriptors =
    "120100020000004009120100000101020301"
    "09021900010100803209040000"
    "01ff00000007058103100001";

// The box, as the handler thread and the test share it.
struct EmulatedBox {
  std::mutex mutex;
  std::vector<uint8_t> info = EncodeSyncBoxInfo({1, 1000000, 1000, 1000000, 10000, "umockdev box"});
  std::vector<std::vector<uint8_t>> requests;  // setup packet and OUT data of each vendor request
  std::deque<std::vector<uint8_t>> pulses;     // to send
  std::vector<UMockdevIoctlData*> waiting;     // interrupt URBs submitted, not filled yet
  std::deque<UMockdevIoctlData*> done;         // URBs to reap, actual_length and status set
  int interrupt_urbs = 0;
};

// A string descriptor: the language list for index 0, else `text` in UTF-16LE.
std::vector<uint8_t> StringDescriptor(uint8_t index) {
  if (index == 0) return {4, 3, 0x09, 0x04};
  const char* text = index == 1 ? "mimic" : index == 2 ? "sync box" : "UMOCK1";
  std::vector<uint8_t> descriptor = {uint8_t(2 + 2 * std::strlen(text)), 3};
  for (const char* c = text; *c != 0; ++c) descriptor.insert(descriptor.end(), {uint8_t(*c), 0});
  return descriptor;
}

// With the box's mutex held: fills the oldest waiting interrupt URB with the next pulse.
void Deliver(EmulatedBox& box) {
  while (!box.waiting.empty() && !box.pulses.empty()) {
    UMockdevIoctlData* urb_data = box.waiting.front();
    box.waiting.erase(box.waiting.begin());
    auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
    const std::vector<uint8_t>& pulse = box.pulses.front();
    const size_t length = std::min(pulse.size(), size_t(urb->buffer_length));
    // The handler shares the test's address space: the buffer is the caller's own.
    std::memcpy(urb->buffer, pulse.data(), length);
    urb->actual_length = int(length);
    urb->status = 0;
    box.pulses.pop_front();
    box.done.push_back(urb_data);
  }
}

void CompleteControl(EmulatedBox& box, UMockdevIoctlData* urb_data) {
  auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
  auto* setup = static_cast<uint8_t*>(urb->buffer);
  const uint8_t type = setup[0], request = setup[1], index = setup[2];
  const size_t length = size_t(setup[6]) | size_t(setup[7]) << 8;
  std::vector<uint8_t> reply;
  urb->status = 0;
  if (type == 0x80 && request == kGetDescriptor && setup[3] == 3) {
    reply = StringDescriptor(index);
  } else if (type == 0xc1 && request == uint8_t(SyncBoxRequest::kGetInfo)) {
    reply = box.info;
  } else if (type == 0x41) {
    box.requests.emplace_back(setup, setup + 8 + length);
  } else {
    urb->status = -EPIPE;  // a stall
  }
  if (type == 0xc1) box.requests.emplace_back(setup, setup + 8);
  const size_t n = std::min(reply.size(), length);
  std::memcpy(setup + 8, reply.data(), n);
  urb->actual_length = int((type & 0x80) != 0 ? n : length);
  box.done.push_back(urb_data);
}

gboolean HandleIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer user_data) {
  EmulatedBox& box = *static_cast<EmulatedBox*>(user_data);
  const gulong request = umockdev_ioctl_client_get_request(client);
  UMockdevIoctlData* argument = umockdev_ioctl_client_get_arg(client);
  std::lock_guard lock(box.mutex);
  switch (request) {
    case USBDEVFS_GET_CAPABILITIES: {
      UMockdevIoctlData* capabilities = umockdev_ioctl_data_resolve(argument, 0, sizeof(uint32_t), nullptr);
      *reinterpret_cast<uint32_t*>(capabilities->data) = USBDEVFS_CAP_BULK_CONTINUATION |
                                                         USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                                         USBDEVFS_CAP_REAP_AFTER_DISCONNECT;
      umockdev_ioctl_data_unref(capabilities);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    // No kernel driver holds the interface, so there is none to detach.
    case USBDEVFS_GETDRIVER:
    case USBDEVFS_IOCTL: umockdev_ioctl_client_complete(client, -1, ENODATA); return TRUE;
    case USBDEVFS_CLAIMINTERFACE:
    case USBDEVFS_RELEASEINTERFACE: umockdev_ioctl_client_complete(client, 0, 0); return TRUE;
    case USBDEVFS_SUBMITURB: {
      UMockdevIoctlData* urb_data = umockdev_ioctl_data_resolve(argument, 0, sizeof(usbdevfs_urb), nullptr);
      auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
      if (urb->type == USBDEVFS_URB_TYPE_CONTROL) {
        CompleteControl(box, urb_data);
      } else if (urb->type == USBDEVFS_URB_TYPE_INTERRUPT && urb->endpoint == 0x81) {
        ++box.interrupt_urbs;
        box.waiting.push_back(urb_data);
        Deliver(box);
      } else {
        umockdev_ioctl_data_unref(urb_data);
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return TRUE;
      }
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_DISCARDURB: {
      // A timed-out read: libusb reaps it next, cancelled.
      const auto found = std::find_if(box.waiting.begin(), box.waiting.end(), [&](UMockdevIoctlData* d) {
        return d->client_addr ==
               gulong(reinterpret_cast<uintptr_t>(*reinterpret_cast<void**>(argument->data)));
      });
      if (found == box.waiting.end()) {
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return TRUE;
      }
      reinterpret_cast<usbdevfs_urb*>((*found)->data)->status = -ENOENT;
      box.done.push_back(*found);
      box.waiting.erase(found);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_REAPURB:
    case USBDEVFS_REAPURBNDELAY: {
      if (box.done.empty()) {
        umockdev_ioctl_client_complete(client, -1, EAGAIN);
        return TRUE;
      }
      UMockdevIoctlData* urb_data = box.done.front();
      box.done.pop_front();
      UMockdevIoctlData* pointer = umockdev_ioctl_data_resolve(argument, 0, sizeof(void*), nullptr);
      umockdev_ioctl_data_set_ptr(pointer, 0, urb_data);
      umockdev_ioctl_data_unref(pointer);
      umockdev_ioctl_data_unref(urb_data);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    default: return FALSE;
  }
}

// One emulated box for the process: libusb's context (SystemUsbTransport's) lives as long.
class SyncBoxUmockdev : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    box_ = new EmulatedBox;
    testbed_ = umockdev_testbed_new();
    handler_ = umockdev_ioctl_base_new();
    g_signal_connect_after(handler_, "handle-ioctl", G_CALLBACK(HandleIoctl), box_);
    ASSERT_TRUE(umockdev_testbed_attach_ioctl(testbed_, "/dev/bus/usb/001/002", handler_, nullptr));
    const std::string device = std::string(
                                   "P: /devices/usb1/1-2\n"
                                   "N: bus/usb/001/002\n"
                                   "E: SUBSYSTEM=usb\n"
                                   "E: DEVTYPE=usb_device\n"
                                   "E: DRIVER=usb\n"
                                   "E: BUSNUM=001\n"
                                   "E: DEVNUM=002\n"
                                   "E: DEVNAME=/dev/bus/usb/001/002\n"
                                   "A: busnum=1\\n\n"
                                   "A: devnum=2\\n\n"
                                   "A: bConfigurationValue=1\\n\n"
                                   "A: speed=12\\n\n"
                                   "H: descriptors=") +
                               kDescriptors + "\n";
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, device.c_str(), nullptr));
  }
  void SetUp() override {
    std::lock_guard lock(box_->mutex);
    box_->requests.clear();
  }

  static EmulatedBox* box_;
  static UMockdevTestbed* testbed_;
  static UMockdevIoctlBase* handler_;
};

EmulatedBox* SyncBoxUmockdev::box_ = nullptr;
UMockdevTestbed* SyncBoxUmockdev::testbed_ = nullptr;
UMockdevIoctlBase* SyncBoxUmockdev::handler_ = nullptr;

TEST_F(SyncBoxUmockdev, LibusbFindsSetsUpAndReadsTheBox) {
  SyncBoxOptions options;
  options.device = "1209:0001:UMOCK1";
  options.rate_hz = 120.0;
  auto box = SyncBox::Open(options);
  ASSERT_TRUE(box.ok()) << box.status().ToString();
  EXPECT_EQ((*box)->Name(), "sync box 1209:0001:UMOCK1 (bus 1 port 2)");
  EXPECT_EQ((*box)->info().firmware, "umockdev box");
  {
    std::lock_guard lock(box_->mutex);
    ASSERT_EQ(box_->requests.size(), 4u);
    EXPECT_EQ(box_->requests[0][1], uint8_t(SyncBoxRequest::kGetInfo));
    EXPECT_EQ(box_->requests[1][1], uint8_t(SyncBoxRequest::kSetRate));
    ASSERT_EQ(box_->requests[1].size(), 12u);
    EXPECT_EQ(box_->requests[1][8] | box_->requests[1][9] << 8 | box_->requests[1][10] << 16, 120000);
    EXPECT_EQ(box_->requests[3][1], uint8_t(SyncBoxRequest::kStart));
    for (uint32_t n = 0; n < 240; ++n) box_->pulses.push_back(EncodeSyncBoxPulse({n, 1000 + n * 8333}));
    Deliver(*box_);
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while ((*box)->Health().pulses < 240 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const SyncBoxHealth health = (*box)->Health();
  EXPECT_EQ(health.pulses, 240);
  EXPECT_EQ(health.missed_pulses, 0);
  EXPECT_EQ(health.bad_packets, 0);
  std::vector<SyncPulse> pulses;
  (*box)->PulsesAfter(-1, &pulses);
  ASSERT_EQ(pulses.size(), 240u);
  EXPECT_EQ(pulses.back().number, 239);

  box->reset();
  std::lock_guard lock(box_->mutex);
  ASSERT_EQ(box_->requests.size(), 5u);
  EXPECT_EQ(box_->requests[4][1], uint8_t(SyncBoxRequest::kStop));
}

TEST_F(SyncBoxUmockdev, TheSerialNumberIsReadFromTheDevice) {
  auto serial = ReadUsbSerialNumber(SystemUsbTransport(), 1, {2}, 0x1209, 0x0001);
  ASSERT_TRUE(serial.has_value());
  EXPECT_EQ(*serial, "UMOCK1");
  EXPECT_FALSE(ReadUsbSerialNumber(SystemUsbTransport(), 1, {2}, 0x1209, 0x0002).has_value());

  SyncBoxOptions options;
  options.device = "1209:0001:OTHER";
  auto box = SyncBox::Open(options);
  ASSERT_FALSE(box.ok());
  EXPECT_THAT(box.status().message(), HasSubstr("UMOCK1 at bus 1 port 2"));
}

}  // namespace
}  // namespace mimic::capture
