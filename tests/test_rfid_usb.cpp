// The RfidReader driver over the production UsbTransport (libusb-1.0 bulk endpoints) against a
// FEIG reader emulated by umockdev: the device sits in the testbed's sysfs (ids, bus and device
// number, the descriptors libusb enumerates) and its usbdevfs node /dev/bus/usb/001/002 is
// answered in this process by a UMockdevIoctlBase "handle-ioctl" handler that claims interface
// 0, takes the ISO-Host requests libusb submits on bulk OUT 0x02 and completes the bulk IN 0x81
// URBs with the answers a test scripts, byte for byte. libusb itself is unmodified; it sees a
// usbfs device and speaks SUBMITURB / REAPURBNDELAY / DISCARDURB to it.
//
// Runs only under the umockdev preload library: ctest starts the binary through
// umockdev-wrapper (tests/devices_rfid.cmake); started any other way every test fails and says
// so.
#include <gtest/gtest.h>

#include "hex_bytes.hpp"
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/rfid/iso_host_commands.hpp"
#include "tlsbim/devices/rfid/rfid_reader.hpp"
#include "tlsbim/devices/rfid/usb_transport.hpp"

namespace tlsbim {
namespace {

using namespace std::chrono_literals;
using dev::DeviceErrc;
using dev::rfid::Bytes;
using dev::rfid::RfidReader;
using dev::rfid::RfidReaderConfig;
using dev::rfid::UsbConfig;
using dev::rfid::UsbTransport;

using test::hex;

std::string to_hex(const Bytes& bytes) {
  std::string s;
  char buf[4];
  for (const auto b : bytes) {
    std::snprintf(buf, sizeof buf, "%02X ", static_cast<unsigned>(b));
    s += buf;
  }
  if (!s.empty()) s.pop_back();
  return s;
}

Bytes frame(std::uint8_t command, const Bytes& payload) {
  auto f = dev::rfid::encode_frame({dev::rfid::FrameKind::standard, 0x00, command, payload});
  EXPECT_TRUE(f.ok()) << f.error().message;
  return f.ok() ? *f : Bytes{};
}

Bytes corrupt_crc(Bytes b) {
  b.back() ^= 0x5A;
  return b;
}

// The answer to one request: the bulk IN transfers it arrives in, in order (each one URB's
// worth; an empty list is no answer at all).
using Answer = std::vector<Bytes>;

std::vector<Bytes> split(const Bytes& b, std::size_t n) {
  std::vector<Bytes> out;
  for (std::size_t i = 0; i < b.size(); i += n) {
    out.emplace_back(b.begin() + static_cast<std::ptrdiff_t>(i), b.begin() + static_cast<std::ptrdiff_t>(std::min(b.size(), i + n)));
  }
  return out;
}

// A FEIG reader on USB bus 1, device 2 (ids 0ab1:0002 unless told otherwise), one
// configuration, interface 0 (vendor class) with bulk IN 0x81 and bulk OUT 0x02, 64-byte
// packets, full speed.
struct DeviceOptions {
  std::uint16_t vendor = 0x0AB1;
  std::uint16_t product = 0x0002;
  int claim_errno = 0;  // e.g. EBUSY: another driver or process holds interface 0
};

class EmulatedUsbReader {
 public:
  using Responder = std::function<Answer(const Bytes& request)>;

  static constexpr const char* kDevNode = "/dev/bus/usb/001/002";

  EmulatedUsbReader(UMockdevTestbed* testbed, DeviceOptions options, Responder responder)
      : options_(options), responder_(std::move(responder)) {
    handler_ = umockdev_ioctl_base_new();
    g_signal_connect(handler_, "handle-ioctl", G_CALLBACK(&EmulatedUsbReader::on_ioctl), this);
    GError* error = nullptr;
    // The handler goes first so that libusb can open the node as soon as the device is there.
    if (!umockdev_testbed_attach_ioctl(testbed, kDevNode, handler_, &error)) {
      ADD_FAILURE() << "umockdev_testbed_attach_ioctl: " << (error ? error->message : "?");
      g_clear_error(&error);
    }
    const std::string device =
        "P: /devices/pci0000:00/0000:00:14.0/usb1/1-1\n"
        "N: bus/usb/001/002\n"
        "E: SUBSYSTEM=usb\n"
        "E: DEVTYPE=usb_device\n"
        "E: DRIVER=usb\n"
        "E: BUSNUM=001\n"
        "E: DEVNUM=002\n"
        "E: DEVNAME=/dev/bus/usb/001/002\n"
        "E: ID_VENDOR_ID=" + id4(options.vendor) + "\n" + "E: ID_MODEL_ID=" + id4(options.product) + "\n" +
        "A: busnum=1\\n\n"
        "A: devnum=2\\n\n"
        "A: bConfigurationValue=1\\n\n"
        "A: bNumConfigurations=1\\n\n"
        "A: speed=12\\n\n" +
        "A: idVendor=" + id4(options.vendor) + "\\n\n" + "A: idProduct=" + id4(options.product) + "\\n\n" +
        "H: descriptors=" + descriptors(options) + "\n";
    if (!umockdev_testbed_add_from_string(testbed, device.c_str(), &error)) {
      ADD_FAILURE() << "umockdev_testbed_add_from_string: " << (error ? error->message : "?");
      g_clear_error(&error);
    }
  }

  // Only once every transport on the device is closed: no ioctl is in flight then.
  ~EmulatedUsbReader() {
    g_signal_handlers_disconnect_by_data(handler_, this);
    std::lock_guard lock(m_);
    for (auto* u : in_flight_) umockdev_ioctl_data_unref(u);
    for (auto* u : done_) umockdev_ioctl_data_unref(u);
    in_flight_.clear();
    done_.clear();
    g_object_unref(handler_);  // the testbed keeps its own reference until it goes
  }
  EmulatedUsbReader(const EmulatedUsbReader&) = delete;
  EmulatedUsbReader& operator=(const EmulatedUsbReader&) = delete;

  // The device descriptor, configuration 1, interface 0 and its two bulk endpoints, as the
  // kernel's sysfs `descriptors` attribute carries them (hex).
  static std::string descriptors(const DeviceOptions& o) {
    const Bytes d = {
        0x12, 0x01, 0x00, 0x02, 0x00, 0x00, 0x00, 0x40,  // device: USB 2.00, vendor-defined, EP0 64 bytes
        static_cast<std::uint8_t>(o.vendor & 0xFF), static_cast<std::uint8_t>(o.vendor >> 8),
        static_cast<std::uint8_t>(o.product & 0xFF), static_cast<std::uint8_t>(o.product >> 8),
        0x00, 0x01, 0x01, 0x02, 0x00, 0x01,                     // bcdDevice 1.00, strings 1/2, one configuration
        0x09, 0x02, 0x20, 0x00, 0x01, 0x01, 0x00, 0x80, 0x32,  // configuration 1: 32 bytes, 1 interface, 100 mA
        0x09, 0x04, 0x00, 0x00, 0x02, 0xFF, 0x00, 0x00, 0x00,  // interface 0: 2 endpoints, vendor class
        0x07, 0x05, 0x81, 0x02, 0x40, 0x00, 0x00,              // endpoint 0x81 bulk IN, 64 bytes
        0x07, 0x05, 0x02, 0x02, 0x40, 0x00, 0x00,              // endpoint 0x02 bulk OUT, 64 bytes
    };
    std::string s;
    char buf[3];
    for (const auto b : d) {
      std::snprintf(buf, sizeof buf, "%02x", static_cast<unsigned>(b));
      s += buf;
    }
    return s;
  }

  // Every bulk OUT transfer the device received, in order.
  std::vector<Bytes> requests() const {
    std::lock_guard lock(m_);
    return requests_;
  }
  // Bytes waiting on bulk IN before the next request, as a late answer would leave them.
  void queue_stale(Bytes b) {
    std::lock_guard lock(m_);
    in_data_.push_back(std::move(b));
  }
  std::size_t pending_in_transfers() const {
    std::lock_guard lock(m_);
    return in_data_.size();
  }
  // From now on every URB fails as on a device that has been pulled out (ENODEV).
  void unplug() {
    std::lock_guard lock(m_);
    unplugged_ = true;
  }
  int claims() const {
    std::lock_guard lock(m_);
    return claims_;
  }
  int releases() const {
    std::lock_guard lock(m_);
    return releases_;
  }
  std::string log() const {
    std::lock_guard lock(m_);
    return log_.str();
  }

 private:
  static std::string id4(std::uint16_t v) {
    char b[8];
    std::snprintf(b, sizeof b, "%04x", static_cast<unsigned>(v));
    return b;
  }

  // Called on umockdev's worker thread for every ioctl on the node.
  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<EmulatedUsbReader*>(self)->handle(client);
  }

  gboolean handle(UMockdevIoctlClient* client) {
    std::lock_guard lock(m_);
    const unsigned long request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(std::uint32_t), nullptr);
        if (d == nullptr) return fail(client, EFAULT);
        const std::uint32_t caps = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                   USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        std::memcpy(d->data, &caps, sizeof caps);
        return ok(client);
      }
      case USBDEVFS_DISCONNECT_CLAIM:  // libusb with auto-detach: detach any kernel driver and claim
      case USBDEVFS_CLAIMINTERFACE: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(unsigned int), nullptr);
        if (d == nullptr) return fail(client, EFAULT);
        unsigned int iface = 0;
        std::memcpy(&iface, d->data, sizeof iface);
        log_ << "claim interface " << iface << "\n";
        if (unplugged_) return fail(client, ENODEV);
        if (options_.claim_errno != 0) return fail(client, options_.claim_errno);
        if (iface != 0) return fail(client, ENOENT);
        ++claims_;
        return ok(client);
      }
      case USBDEVFS_RELEASEINTERFACE:
        ++releases_;
        log_ << "release interface\n";
        return ok(client);
      case USBDEVFS_IOCTL:  // re-attaching the kernel driver after release: there is none
        return fail(client, ENODATA);
      case USBDEVFS_SUBMITURB: return submit(client, arg);
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: return reap(client, arg);
      case USBDEVFS_DISCARDURB: return discard(client, arg);
      default:
        log_ << "unhandled ioctl 0x" << std::hex << request << std::dec << "\n";
        return fail(client, ENOTTY);
    }
  }

  static gboolean ok(UMockdevIoctlClient* client) {
    umockdev_ioctl_client_complete(client, 0, 0);
    return TRUE;
  }
  static gboolean fail(UMockdevIoctlClient* client, int err) {
    umockdev_ioctl_client_complete(client, -1, err);
    return TRUE;
  }

  gboolean submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    UMockdevIoctlData* urb_data = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
    if (urb_data == nullptr) return fail(client, EFAULT);
    auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
    if (unplugged_) return fail(client, ENODEV);
    if (urb->type != USBDEVFS_URB_TYPE_BULK || (urb->endpoint != 0x02 && urb->endpoint != 0x81) || urb->buffer_length < 0) {
      log_ << "refused URB type " << int{urb->type} << " endpoint " << int{urb->endpoint} << "\n";
      return fail(client, EINVAL);
    }
    const auto length = static_cast<std::size_t>(urb->buffer_length);
    UMockdevIoctlData* buffer = umockdev_ioctl_data_resolve(urb_data, G_STRUCT_OFFSET(usbdevfs_urb, buffer), length, nullptr);
    if (buffer == nullptr && length > 0) return fail(client, EFAULT);
    umockdev_ioctl_data_ref(urb_data);  // kept until reaped
    if (urb->endpoint == 0x02) {
      Bytes request(buffer->data, buffer->data + length);
      log_ << "OUT " << to_hex(request) << "\n";
      requests_.push_back(request);
      for (auto& transfer : responder_(request)) in_data_.push_back(std::move(transfer));
      urb->actual_length = urb->buffer_length;
      urb->status = 0;
      done_.push_back(urb_data);
    } else {
      in_flight_.push_back(urb_data);
    }
    serve_in();
    return ok(client);
  }

  // Completes waiting IN URBs with the queued transfers, one transfer (or its first
  // buffer_length bytes) per URB.
  void serve_in() {
    while (!in_flight_.empty() && !in_data_.empty()) {
      UMockdevIoctlData* urb_data = in_flight_.front();
      in_flight_.pop_front();
      auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
      Bytes& next = in_data_.front();
      const std::size_t n = std::min(next.size(), static_cast<std::size_t>(urb->buffer_length));
      std::memcpy(urb->buffer, next.data(), n);  // the local copy umockdev writes back on reap
      urb->actual_length = static_cast<int>(n);
      urb->status = 0;
      log_ << "IN  " << to_hex(Bytes(next.begin(), next.begin() + static_cast<std::ptrdiff_t>(n))) << "\n";
      next.erase(next.begin(), next.begin() + static_cast<std::ptrdiff_t>(n));
      if (next.empty()) in_data_.pop_front();
      done_.push_back(urb_data);
    }
  }

  gboolean reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    if (done_.empty()) return fail(client, unplugged_ ? ENODEV : EAGAIN);
    UMockdevIoctlData* urb_data = done_.front();
    done_.pop_front();
    UMockdevIoctlData* where = umockdev_ioctl_data_resolve(arg, 0, sizeof(void*), nullptr);
    if (where == nullptr) {
      umockdev_ioctl_data_unref(urb_data);
      return fail(client, EFAULT);
    }
    umockdev_ioctl_data_set_ptr(where, 0, urb_data);  // holds its own reference
    umockdev_ioctl_data_unref(urb_data);
    return ok(client);
  }

  gboolean discard(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    gulong addr = 0;
    std::memcpy(&addr, arg->data, sizeof addr);  // the argument is the URB's address itself
    for (auto it = in_flight_.begin(); it != in_flight_.end(); ++it) {
      if ((*it)->client_addr == addr) {
        auto* urb = reinterpret_cast<usbdevfs_urb*>((*it)->data);
        urb->status = -ENOENT;
        urb->actual_length = 0;
        done_.push_back(*it);
        in_flight_.erase(it);
        return ok(client);
      }
    }
    return fail(client, EINVAL);  // completed already
  }

  DeviceOptions options_;
  Responder responder_;
  UMockdevIoctlBase* handler_ = nullptr;

  mutable std::mutex m_;
  std::vector<Bytes> requests_;
  std::deque<Bytes> in_data_;
  std::deque<UMockdevIoctlData*> in_flight_;
  std::deque<UMockdevIoctlData*> done_;
  bool unplugged_ = false;
  int claims_ = 0;
  int releases_ = 0;
  std::ostringstream log_;
};

// A scripted reader: the i-th request must be expected[i].first and gets expected[i].second;
// anything past the script, or a request other than the script's, gets no answer.
struct Exchange {
  Bytes request;
  Answer answer;
};
EmulatedUsbReader::Responder script(std::vector<Exchange> exchanges) {
  auto state = std::make_shared<std::pair<std::vector<Exchange>, std::size_t>>(std::move(exchanges), 0);
  return [state](const Bytes& request) -> Answer {
    auto& [list, next] = *state;
    if (next >= list.size() || list[next].request != request) return {};
    return list[next++].answer;
  };
}

class RfidUsbEmulated : public ::testing::Test {
 protected:
  void SetUp() override {
    testbed_ = umockdev_testbed_new();
    ASSERT_NE(testbed_, nullptr);
    ASSERT_TRUE(umockdev_in_mock_environment())
        << "not running under the umockdev preload library: start this binary through umockdev-wrapper "
           "(ctest does; install Debian's umockdev with scripts/setup.sh)";
  }
  void TearDown() override {
    usb_.reset();
    reader_.reset();
    if (testbed_ != nullptr) g_object_unref(testbed_);
  }

  EmulatedUsbReader& plug(EmulatedUsbReader::Responder responder, DeviceOptions options = {}) {
    reader_ = std::make_unique<EmulatedUsbReader>(testbed_, options, std::move(responder));
    return *reader_;
  }
  UsbTransport& open() {
    auto usb = UsbTransport::open(UsbConfig{});
    if (!usb.ok()) {
      ADD_FAILURE() << usb.error().message << "\ndevice log:\n" << (reader_ ? reader_->log() : "");
      throw std::runtime_error("open failed");
    }
    usb_ = std::move(*usb);
    return *usb_;
  }
  std::string device_log() const { return reader_ ? "\ndevice log:\n" + reader_->log() : ""; }

  UMockdevTestbed* testbed_ = nullptr;
  std::unique_ptr<EmulatedUsbReader> reader_;
  std::unique_ptr<UsbTransport> usb_;
};

// Documented exchanges (docs/devices/rfid-iso-host.md, checked in test_rfid_codec.cpp).
const Bytes kReaderInfoRequest = hex("06 FF 66 00 CD BF");
const Bytes kReaderInfoAnswer = hex("11 00 66 00 03 10 00 4C 80 00 10 04 00 04 00 00 B7");
const Bytes kInventoryRequest = hex("07 FF B0 01 00 1C 56");
const Bytes kInventoryAnswerIso15693 = hex("11 00 B0 00 01 03 00 E0 04 01 00 12 34 56 78 D8 35");
const Bytes kInventoryAntRequest = hex("08 FF B0 01 10 01 2A 63");
const Bytes kInventoryMoreAntRequest = hex("08 FF B0 01 90 01 E6 EF");
const Bytes kInventoryAnswerMoreEpc = hex("1E 00 B0 94 01 01 84 00 0C E2 80 11 70 00 00 02 0A 1B 2C 3D 41 01 01 41 00 00 00 00 FA BF");

TEST_F(RfidUsbEmulated, FindsClaimsAndReleasesTheReader) {
  auto& dev = plug(script({}));
  {
    auto& usb = open();
    EXPECT_EQ(usb.endpoint(), "usb 0ab1:0002");
    EXPECT_EQ(usb.frame_kind(), dev::rfid::FrameKind::standard);
    EXPECT_EQ(dev.claims(), 1) << dev.log();
    EXPECT_EQ(dev.releases(), 0);
    usb_.reset();
  }
  EXPECT_EQ(dev.releases(), 1) << dev.log();
}

TEST_F(RfidUsbEmulated, ReaderInfoDocumentedExchange) {
  auto& dev = plug(script({{kReaderInfoRequest, {kReaderInfoAnswer}}}));
  RfidReader reader(open());
  auto info = reader.reader_info();
  ASSERT_TRUE(info.ok()) << info.error().message << device_log();
  EXPECT_EQ(info->sw_rev, 0x0310);
  EXPECT_EQ(info->d_rev, 0x00);
  EXPECT_EQ(info->hw_type, 0x4C);
  EXPECT_EQ(info->sw_type, 0x80);
  EXPECT_EQ(info->tr_type, 0x0010);
  EXPECT_EQ(info->rx_buf, 0x0400);
  EXPECT_EQ(info->tx_buf, 0x0400);
  EXPECT_EQ(dev.requests(), std::vector<Bytes>{kReaderInfoRequest});
}

TEST_F(RfidUsbEmulated, InventoryDocumentedExchange) {
  auto& dev = plug(script({{kInventoryRequest, {kInventoryAnswerIso15693}}}));
  RfidReader reader(open(), RfidReaderConfig{.antenna_mask = std::nullopt});
  auto tags = reader.inventory();
  ASSERT_TRUE(tags.ok()) << tags.error().message << device_log();
  ASSERT_EQ(tags->size(), 1u);
  EXPECT_EQ((*tags)[0].id, "E004010012345678");
  EXPECT_EQ((*tags)[0].tr_type, dev::rfid::kTrTypeIso15693);
  EXPECT_FALSE((*tags)[0].rssi_dbm.has_value());
  EXPECT_EQ((*tags)[0].antenna, 0);
  EXPECT_EQ(dev.requests(), std::vector<Bytes>{kInventoryRequest});
}

TEST_F(RfidUsbEmulated, InventoryFollowsMorePagesAcrossBulkTransfers) {
  // Page 2: two new tags, the best of their antenna records counts, and the page-1 tag again.
  dev::rfid::InventoryPage page2;
  page2.status = dev::rfid::status::ok;
  page2.transponders = {
      {dev::rfid::kTrTypeEpcGen2, 0x00, 0x00, hex("30 08 33 B2 DD D9 01 40 00 00 00 01"), {{1, 0x48}, {2, 0x3C}}},
      {dev::rfid::kTrTypeEpcGen2, 0x00, 0x00, hex("30 08 33 B2 DD D9 01 40 00 00 00 02"), {{2, 0x50}}},
      {dev::rfid::kTrTypeEpcGen2, 0x00, 0x00, hex("E2 80 11 70 00 00 02 0A 1B 2C 3D 41"), {{1, 0x40}}},
  };
  const Bytes page2_frame = frame(dev::rfid::kCmdIsoHost, dev::rfid::encode_inventory_payload(page2, true));
  ASSERT_GT(page2_frame.size(), 64u);  // more than one 64-byte packet
  auto& dev = plug(script({
      {kInventoryAntRequest, {kInventoryAnswerMoreEpc}},
      {kInventoryMoreAntRequest, split(page2_frame, 16)},  // the reader hands it out in four pieces
  }));
  RfidReader reader(open());
  auto tags = reader.inventory();
  ASSERT_TRUE(tags.ok()) << tags.error().message << device_log();
  ASSERT_EQ(tags->size(), 3u) << device_log();
  EXPECT_EQ((*tags)[0].id, "E28011700000020A1B2C3D41");
  EXPECT_EQ((*tags)[0].tr_type, dev::rfid::kTrTypeEpcGen2);
  EXPECT_EQ((*tags)[0].rssi_dbm, -65.0);
  EXPECT_EQ((*tags)[0].antenna, 1);
  EXPECT_EQ((*tags)[1].id, "300833B2DDD9014000000001");
  EXPECT_EQ((*tags)[1].rssi_dbm, -60.0);
  EXPECT_EQ((*tags)[1].antenna, 2);
  EXPECT_EQ((*tags)[2].id, "300833B2DDD9014000000002");
  EXPECT_EQ((*tags)[2].rssi_dbm, -80.0);
  EXPECT_EQ((*tags)[2].antenna, 2);
  EXPECT_EQ(dev.requests(), (std::vector<Bytes>{kInventoryAntRequest, kInventoryMoreAntRequest}));
}

TEST_F(RfidUsbEmulated, CorruptCrcIsRetried) {
  auto& dev = plug(script({
      {kReaderInfoRequest, {corrupt_crc(kReaderInfoAnswer)}},
      {kReaderInfoRequest, {kReaderInfoAnswer}},
  }));
  RfidReader reader(open());
  auto info = reader.reader_info();
  ASSERT_TRUE(info.ok()) << info.error().message << device_log();
  EXPECT_EQ(info->sw_rev, 0x0310);
  EXPECT_EQ(dev.requests(), (std::vector<Bytes>{kReaderInfoRequest, kReaderInfoRequest}));
}

TEST_F(RfidUsbEmulated, CorruptCrcEveryTimeIsReported) {
  auto& dev = plug([](const Bytes&) { return Answer{corrupt_crc(kReaderInfoAnswer)}; });
  RfidReader reader(open());
  auto info = reader.reader_info();
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.error().code, make_error_code(DeviceErrc::bad_frame)) << info.error().message;
  EXPECT_NE(info.error().message.find("usb 0ab1:0002"), std::string::npos) << info.error().message;
  EXPECT_NE(info.error().message.find("after 3 attempts"), std::string::npos) << info.error().message;
  EXPECT_NE(info.error().message.find("CRC"), std::string::npos) << info.error().message;
  EXPECT_EQ(dev.requests().size(), 3u);
}

TEST_F(RfidUsbEmulated, CorruptInventoryPageRestartsTheInventory) {
  auto& dev = plug(script({
      {kInventoryAntRequest, {kInventoryAnswerMoreEpc}},
      {kInventoryMoreAntRequest, {corrupt_crc(frame(dev::rfid::kCmdIsoHost, hex("00 00")))}},
      {kInventoryAntRequest, {kInventoryAnswerMoreEpc}},
      {kInventoryMoreAntRequest, {frame(dev::rfid::kCmdIsoHost, hex("00 00"))}},
  }));
  RfidReader reader(open());
  auto tags = reader.inventory();
  ASSERT_TRUE(tags.ok()) << tags.error().message << device_log();
  ASSERT_EQ(tags->size(), 1u);
  EXPECT_EQ((*tags)[0].id, "E28011700000020A1B2C3D41");
  EXPECT_EQ(dev.requests(),
            (std::vector<Bytes>{kInventoryAntRequest, kInventoryMoreAntRequest, kInventoryAntRequest, kInventoryMoreAntRequest}));
}

TEST_F(RfidUsbEmulated, TruncatedAnswerIsRetried) {
  const Bytes head(kReaderInfoAnswer.begin(), kReaderInfoAnswer.begin() + 9);
  auto& dev = plug(script({
      {kReaderInfoRequest, {head}},  // ... and the rest never comes
      {kReaderInfoRequest, {kReaderInfoAnswer}},
  }));
  RfidReader reader(open());
  auto info = reader.reader_info();
  ASSERT_TRUE(info.ok()) << info.error().message << device_log();
  EXPECT_EQ(info->rx_buf, 0x0400);
  EXPECT_EQ(dev.requests().size(), 2u);
}

TEST_F(RfidUsbEmulated, SilentReaderTimesOut) {
  auto& dev = plug([](const Bytes&) { return Answer{}; });
  RfidReader reader(open(), RfidReaderConfig{.timeout = 150ms});
  const auto t0 = std::chrono::steady_clock::now();
  auto info = reader.reader_info();
  const auto took = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.error().code, make_error_code(DeviceErrc::timeout)) << info.error().message;
  EXPECT_NE(info.error().message.find("usb 0ab1:0002"), std::string::npos) << info.error().message;
  EXPECT_NE(info.error().message.find("did not answer in time"), std::string::npos) << info.error().message;
  EXPECT_GE(took, 150ms);
  EXPECT_LT(took, 2s);
  EXPECT_EQ(dev.requests(), std::vector<Bytes>{kReaderInfoRequest});  // a timeout is not retried
}

TEST_F(RfidUsbEmulated, StaleInputIsDroppedBeforeARequest) {
  auto& dev = plug(script({{kInventoryRequest, {kInventoryAnswerIso15693}}}));
  auto& usb = open();
  dev.queue_stale(kReaderInfoAnswer);  // a late answer to an earlier request
  dev.queue_stale(hex("00 00 00"));
  RfidReader reader(usb, RfidReaderConfig{.antenna_mask = std::nullopt});
  auto tags = reader.inventory();
  ASSERT_TRUE(tags.ok()) << tags.error().message << device_log();
  ASSERT_EQ(tags->size(), 1u);
  EXPECT_EQ((*tags)[0].id, "E004010012345678");
  EXPECT_EQ(dev.pending_in_transfers(), 0u);
}

TEST_F(RfidUsbEmulated, UnpluggedReaderIsDisconnected) {
  auto& dev = plug(script({{kReaderInfoRequest, {kReaderInfoAnswer}}}));
  RfidReader reader(open());
  dev.unplug();
  auto info = reader.reader_info();
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.error().code, make_error_code(DeviceErrc::disconnected)) << info.error().message << device_log();
  EXPECT_NE(info.error().message.find("usb 0ab1:0002"), std::string::npos) << info.error().message;
}

TEST_F(RfidUsbEmulated, BusyInterfaceIsReported) {
  plug(script({}), DeviceOptions{.claim_errno = EBUSY});
  auto usb = UsbTransport::open(UsbConfig{});
  ASSERT_FALSE(usb.ok());
  EXPECT_EQ(usb.error().code, make_error_code(DeviceErrc::busy)) << usb.error().message;
  EXPECT_NE(usb.error().message.find("cannot claim interface 0"), std::string::npos) << usb.error().message;
  EXPECT_NE(usb.error().message.find("usb 0ab1:0002"), std::string::npos) << usb.error().message;
}

TEST_F(RfidUsbEmulated, NoDeviceOnTheBus) {
  auto usb = UsbTransport::open(UsbConfig{});
  ASSERT_FALSE(usb.ok());
  EXPECT_EQ(usb.error().code, make_error_code(DeviceErrc::not_available)) << usb.error().message;
  EXPECT_NE(usb.error().message.find("usb 0ab1:0002"), std::string::npos) << usb.error().message;
}

TEST_F(RfidUsbEmulated, OtherDeviceIsNotTakenForTheReader) {
  auto& dev = plug(script({}), DeviceOptions{.vendor = 0x046D, .product = 0xC52B});
  auto usb = UsbTransport::open(UsbConfig{});
  ASSERT_FALSE(usb.ok());
  EXPECT_EQ(usb.error().code, make_error_code(DeviceErrc::not_available)) << usb.error().message;
  EXPECT_EQ(dev.claims(), 0);
  // ... while asking for its ids finds it.
  auto other = UsbTransport::open(UsbConfig{.vendor_id = 0x046D, .product_id = 0xC52B});
  ASSERT_TRUE(other.ok()) << other.error().message << dev.log();
  EXPECT_EQ((*other)->endpoint(), "usb 046d:c52b");
}

}  // namespace
}  // namespace tlsbim
