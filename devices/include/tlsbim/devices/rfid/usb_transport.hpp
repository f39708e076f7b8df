// ISO-Host frames over USB bulk endpoints (libusb-1.0). The reader is found by vendor and
// product id; without it, open() returns DeviceErrc::not_available naming the ids.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "tlsbim/devices/rfid/rfid_transport.hpp"

namespace tlsbim::dev::rfid {

struct UsbConfig {
  std::uint16_t vendor_id = 0x0AB1;   // FEIG ELECTRONIC
  std::uint16_t product_id = 0x0002;  // set to the reader's product id (lsusb)
  int interface_number = 0;
  std::uint8_t endpoint_out = 0x02;
  std::uint8_t endpoint_in = 0x81;
  FrameKind frame_kind = FrameKind::standard;
  std::chrono::milliseconds inter_packet_timeout{20};
};

class UsbTransport final : public RfidTransport {
 public:
  static Result<std::unique_ptr<UsbTransport>> open(const UsbConfig& config);
  ~UsbTransport() override;
  UsbTransport(const UsbTransport&) = delete;
  UsbTransport& operator=(const UsbTransport&) = delete;

  Result<Bytes> transact(std::span<const std::uint8_t> request, std::chrono::milliseconds timeout) override;
  FrameKind frame_kind() const override { return config_.frame_kind; }
  std::string endpoint() const override;

 private:
  struct Handle;  // libusb context and device handle, kept out of this header
  UsbTransport(UsbConfig config, std::unique_ptr<Handle> handle);
  UsbConfig config_;
  std::unique_ptr<Handle> handle_;
};

}  // namespace tlsbim::dev::rfid
