#include "device_factory.hpp"

#include "tlsbim/devices/can/socket_can_channel.hpp"
#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/rfid/rfid_reader.hpp"
#include "tlsbim/devices/rfid/serial_transport.hpp"
#include "tlsbim/devices/rfid/tcp_transport.hpp"
#include "tlsbim/devices/rfid/usb_transport.hpp"
#include "tlsbim/devices/robot/robot_base.hpp"

namespace tlsbim::app {
namespace {

// A driver that owns the transport it holds by reference: the transport is a base class
// constructed first and destroyed last (base-from-member).
template <class Transport>
struct TransportHolder {
  std::unique_ptr<Transport> transport;
};

struct OwningRobotBase final : private TransportHolder<dev::CanChannel>, public dev::RobotBase {
  OwningRobotBase(std::unique_ptr<dev::CanChannel> channel, const dev::RobotBaseConfig& config)
      : TransportHolder<dev::CanChannel>{std::move(channel)}, dev::RobotBase(*transport, config) {}
};

struct OwningRfidReader final : private TransportHolder<dev::rfid::RfidTransport>, public dev::rfid::RfidReader {
  explicit OwningRfidReader(std::unique_ptr<dev::rfid::RfidTransport> link)
      : TransportHolder<dev::rfid::RfidTransport>{std::move(link)}, dev::rfid::RfidReader(*transport) {}
};

class ConfiguredDevices final : public acq::StationDevices {
 public:
  ConfiguredDevices(const acq::StationConfig& config, DeviceWiring wiring) : config_(config), wiring_(std::move(wiring)) {}

  Result<std::unique_ptr<dev::MobileBase>> open_base() override {
    auto channel = open_can();
    if (!channel) return std::move(channel).error();
    dev::RobotBaseConfig rc;
    rc.time_scale = wiring_.clock ? 1.0 : config_.robot.time_scale;  // an injected clock is the base's time
    rc.clock = wiring_.clock;
    rc.max_linear_speed = config_.max_linear_speed;
    rc.max_angular_speed = config_.max_angular_speed;
    return std::unique_ptr<dev::MobileBase>(std::make_unique<OwningRobotBase>(std::move(channel).value(), rc));
  }

  Result<std::unique_ptr<dev::tls::TlsUnit>> open_scanner() override {
    dev::tls::TlsUnitConfig tc;
    tc.clock = wiring_.clock;
    return dev::tls::TlsUnit::connect(config_.tls.host, config_.tls.modbus_port, tc);
  }

  Result<std::unique_ptr<dev::rfid::TagReader>> open_tag_reader() override {
    auto link = open_rfid_link();
    if (!link) return std::move(link).error();
    return std::unique_ptr<dev::rfid::TagReader>(std::make_unique<OwningRfidReader>(std::move(link).value()));
  }

 private:
  Result<std::unique_ptr<dev::CanChannel>> open_can() const {
    if (wiring_.open_can_bus) return wiring_.open_can_bus();
    if (!config_.robot.can_bus.empty()) {
      auto c = dev::VirtualCanChannel::connect(config_.robot.can_bus);
      if (!c) return std::move(c).error();
      return std::unique_ptr<dev::CanChannel>(std::move(c).value());
    }
    dev::SocketCanConfig sc;
    sc.interface = config_.robot.can_interface;
    auto c = dev::SocketCanChannel::open(sc);
    if (!c) return std::move(c).error();
    return std::unique_ptr<dev::CanChannel>(std::move(c).value());
  }

  Result<std::unique_ptr<dev::rfid::RfidTransport>> open_rfid_link() const {
    if (!config_.rfid.serial.empty()) {
      dev::rfid::SerialConfig sc;
      sc.path = config_.rfid.serial;
      sc.baud = config_.rfid.baud;
      auto t = dev::rfid::SerialTransport::open(sc);
      if (!t) return std::move(t).error();
      return std::unique_ptr<dev::rfid::RfidTransport>(std::move(t).value());
    }
    if (config_.rfid.tcp_port != 0) {
      dev::rfid::TcpConfig tc;
      tc.host = config_.rfid.tcp_host;
      tc.port = config_.rfid.tcp_port;
      tc.clock = wiring_.clock;
      auto t = dev::rfid::TcpTransport::connect(tc);
      if (!t) return std::move(t).error();
      return std::unique_ptr<dev::rfid::RfidTransport>(std::move(t).value());
    }
    auto t = dev::rfid::UsbTransport::open({});
    if (!t) return std::move(t).error();
    return std::unique_ptr<dev::rfid::RfidTransport>(std::move(t).value());
  }

  const acq::StationConfig& config_;
  DeviceWiring wiring_;
};

}  // namespace

std::unique_ptr<acq::StationDevices> make_station_devices(const acq::StationConfig& config, DeviceWiring wiring) {
  return std::make_unique<ConfiguredDevices>(config, std::move(wiring));
}

}  // namespace tlsbim::app
