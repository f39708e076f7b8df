#include "tlsbim/devices/rfid/usb_transport.hpp"

#include <libusb-1.0/libusb.h>

#include <algorithm>
#include <cstdio>

#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::rfid {
namespace {

std::string usb_ids(const UsbConfig& c) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04x:%04x", static_cast<unsigned>(c.vendor_id), static_cast<unsigned>(c.product_id));
  return buf;
}

DeviceErrc code_of(int rc) {
  switch (rc) {
    case LIBUSB_ERROR_TIMEOUT: return DeviceErrc::timeout;
    case LIBUSB_ERROR_NO_DEVICE: return DeviceErrc::disconnected;
    case LIBUSB_ERROR_NOT_FOUND: return DeviceErrc::not_available;
    case LIBUSB_ERROR_BUSY: return DeviceErrc::busy;
    default: return DeviceErrc::io;
  }
}

}  // namespace

struct UsbTransport::Handle {
  libusb_context* context = nullptr;
  libusb_device_handle* device = nullptr;
  int claimed = -1;
  ~Handle() {
    if (device != nullptr && claimed >= 0) libusb_release_interface(device, claimed);
    if (device != nullptr) libusb_close(device);
    if (context != nullptr) libusb_exit(context);
  }
};

UsbTransport::UsbTransport(UsbConfig config, std::unique_ptr<Handle> handle) : config_(config), handle_(std::move(handle)) {}
UsbTransport::~UsbTransport() = default;

std::string UsbTransport::endpoint() const { return "usb " + usb_ids(config_); }

Result<std::unique_ptr<UsbTransport>> UsbTransport::open(const UsbConfig& config) {
  const std::string where = "RFID reader on usb " + usb_ids(config);
  auto h = std::make_unique<Handle>();
  if (const int rc = libusb_init(&h->context); rc != 0) {
    h->context = nullptr;
    return device_error(DeviceErrc::not_available, where + ": USB is not available here (libusb_init: " + libusb_strerror(rc) + ")");
  }
  h->device = libusb_open_device_with_vid_pid(h->context, config.vendor_id, config.product_id);
  if (h->device == nullptr) {
    return device_error(DeviceErrc::not_available, where + ": no such device (is it plugged in, and may this user open it? check lsusb and the udev rules)");
  }
  libusb_set_auto_detach_kernel_driver(h->device, 1);
  if (const int rc = libusb_claim_interface(h->device, config.interface_number); rc != 0) {
    return device_error(code_of(rc), where + ": cannot claim interface " + std::to_string(config.interface_number) + ": " + libusb_strerror(rc));
  }
  h->claimed = config.interface_number;
  return std::unique_ptr<UsbTransport>(new UsbTransport(config, std::move(h)));
}

Result<Bytes> UsbTransport::transact(std::span<const std::uint8_t> request, std::chrono::milliseconds timeout) {
  const std::string where = "RFID reader on " + endpoint();
  const auto ms = [](std::chrono::milliseconds d) { return static_cast<unsigned>(std::max<long long>(1, d.count())); };
  std::uint8_t stale[512];
  int got = 0;
  while (libusb_bulk_transfer(handle_->device, config_.endpoint_in, stale, sizeof stale, &got, 1) == 0 && got > 0) {
  }
  Bytes out(request.begin(), request.end());
  int sent = 0;
  if (const int rc = libusb_bulk_transfer(handle_->device, config_.endpoint_out, out.data(), static_cast<int>(out.size()), &sent, ms(timeout));
      rc != 0 || sent != static_cast<int>(out.size())) {
    return device_error(rc != 0 ? code_of(rc) : DeviceErrc::io, where + ": bulk write failed: " + (rc != 0 ? libusb_strerror(rc) : "short write"));
  }
  Bytes buf;
  for (;;) {
    const auto declared = declared_frame_size(buf);
    if (declared && buf.size() >= *declared) return buf;
    std::uint8_t chunk[512];
    int n = 0;
    const int rc = libusb_bulk_transfer(handle_->device, config_.endpoint_in, chunk, sizeof chunk, &n,
                                        ms(buf.empty() ? timeout : config_.inter_packet_timeout));
    if (n > 0) buf.insert(buf.end(), chunk, chunk + n);
    if (rc == LIBUSB_ERROR_TIMEOUT && n == 0) {
      if (buf.empty()) return device_error(DeviceErrc::timeout, where + " did not answer in time");
      return buf;  // truncated: decode_frame names it
    }
    if (rc != 0 && rc != LIBUSB_ERROR_TIMEOUT) return device_error(code_of(rc), where + ": bulk read failed: " + libusb_strerror(rc));
  }
}

}  // namespace tlsbim::dev::rfid
