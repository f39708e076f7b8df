// The TLS unit's Modbus side as docs/devices/tls-modbus.md and the Modbus spec state it: the pure
// request checks byte for byte, then the simulated unit driven by a raw client over TCP (no
// libmodbus on the client side, so nothing smooths over what the unit answers).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "hex_bytes.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/tls/modbus_request.hpp"
#include "tlsbim/devices/tls/register_map.hpp"
#include "tlsbim/devices/tls/tcp_socket.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls/tls_unit_simulator.hpp"

namespace tlsbim::dev::tls {
namespace {

using namespace std::chrono_literals;
using test::hex;
using Bytes = std::vector<std::uint8_t>;

std::optional<std::uint8_t> exception_for(const std::string& pdu) {
  const Bytes b = hex(pdu);
  return modbus::request_exception(b);
}

TEST(ModbusRequest, ServedRequestsHaveNoException) {
  EXPECT_EQ(exception_for("04 00 00 00 1C"), std::nullopt);  // identity 0..27
  EXPECT_EQ(exception_for("04 00 64 00 0F"), std::nullopt);  // status + compensator 100..114
  EXPECT_EQ(exception_for("03 00 00 00 07"), std::nullopt);
  EXPECT_EQ(exception_for("01 00 00 00 02"), std::nullopt);
  EXPECT_EQ(exception_for("05 00 01 FF 00"), std::nullopt);
  EXPECT_EQ(exception_for("05 00 00 00 00"), std::nullopt);
  EXPECT_EQ(exception_for("06 00 06 0F A0"), std::nullopt);
  EXPECT_EQ(exception_for("10 00 00 00 02 04 00 C8 00 C8"), std::nullopt);
}

TEST(ModbusRequest, UnmappedAddressesAreIllegalDataAddress) {
  EXPECT_EQ(exception_for("04 00 1C 00 01"), 0x02);  // register 28
  EXPECT_EQ(exception_for("04 00 63 00 01"), 0x02);  // register 99
  EXPECT_EQ(exception_for("04 00 14 00 0A"), 0x02);  // 20..29 runs past the identity
  EXPECT_EQ(exception_for("04 00 73 00 01"), 0x02);  // register 115
  EXPECT_EQ(exception_for("04 00 00 00 73"), 0x02);  // 0..114 spans the hole 28..99
  EXPECT_EQ(exception_for("03 00 06 00 02"), 0x02);
  EXPECT_EQ(exception_for("01 00 01 00 02"), 0x02);
  EXPECT_EQ(exception_for("05 00 02 FF 00"), 0x02);
  EXPECT_EQ(exception_for("06 00 07 00 01"), 0x02);
  EXPECT_EQ(exception_for("10 00 06 00 02 04 00 01 00 01"), 0x02);
}

TEST(ModbusRequest, QuantitiesValuesAndLengthsOutOfRangeAreIllegalDataValue) {
  EXPECT_EQ(exception_for("03 00 00 00 00"), 0x03);     // quantity 0
  EXPECT_EQ(exception_for("04 00 00 00 7E"), 0x03);     // 126 > 125
  EXPECT_EQ(exception_for("01 00 00 07 D1"), 0x03);     // 2001 coils
  EXPECT_EQ(exception_for("05 00 00 12 34"), 0x03);     // a coil is 0x0000 or 0xFF00
  EXPECT_EQ(exception_for("03 00 00 00 01 00"), 0x03);  // one byte too many
  EXPECT_EQ(exception_for("03 00 00"), 0x03);           // too short
  EXPECT_EQ(exception_for("10 00 00 00 02 03 00 C8 00"), 0x03);     // byte count != 2 x quantity
  EXPECT_EQ(exception_for("10 00 00 00 02 04 00 C8 00"), 0x03);     // fewer bytes than counted
  EXPECT_EQ(exception_for("10 00 00 00 7C F8"), 0x03);              // 124 registers
  // Quantity is checked before address (spec §6 diagrams): out of both gives 0x03.
  EXPECT_EQ(exception_for("04 00 1C 00 00"), 0x03);
}

TEST(ModbusRequest, UnsupportedFunctionsAreIllegalFunction) {
  for (const int fc : {0x00, 0x02, 0x07, 0x08, 0x0B, 0x0C, 0x0F, 0x11, 0x14, 0x15, 0x16, 0x17, 0x18, 0x2B, 0x41, 0x64, 0x80, 0x84, 0xFF}) {
    const Bytes pdu{static_cast<std::uint8_t>(fc), 0, 0, 0, 1};
    EXPECT_EQ(modbus::request_exception(pdu), 0x01) << "function " << fc;
  }
  EXPECT_EQ(modbus::request_exception({}), 0x01);
  EXPECT_EQ(modbus::exception_pdu(0x04, 0x02), (std::array<std::uint8_t, 2>{0x84, 0x02}));
  EXPECT_EQ(modbus::exception_pdu(0x90, 0x01), (std::array<std::uint8_t, 2>{0x90, 0x01}));
}

TEST(ModbusRequest, TheMbapHeaderIsChecked) {
  const auto mbap = [](const std::string& text) {
    const Bytes b = hex(text);
    return modbus::decode_mbap(std::span<const std::uint8_t, modbus::kMbapSize>(b.data(), modbus::kMbapSize));
  };
  const modbus::Mbap h = mbap("12 34 00 00 00 06 FF");
  EXPECT_EQ(h.transaction, 0x1234);
  EXPECT_EQ(h.pdu_size(), 5u);
  EXPECT_EQ(h.unit, 0xFF);
  EXPECT_EQ(modbus::check_mbap(h), modbus::MbapVerdict::ok);
  EXPECT_EQ(modbus::check_mbap(mbap("00 01 00 01 00 06 FF")), modbus::MbapVerdict::not_modbus);
  EXPECT_EQ(modbus::check_mbap(mbap("00 01 00 00 00 01 FF")), modbus::MbapVerdict::bad_length);  // no function code
  EXPECT_EQ(modbus::check_mbap(mbap("00 01 00 00 00 FE FF")), modbus::MbapVerdict::ok);          // 253-byte PDU
  EXPECT_EQ(modbus::check_mbap(mbap("00 01 00 00 00 FF FF")), modbus::MbapVerdict::bad_length);
  EXPECT_EQ(modbus::check_mbap(mbap("00 01 00 00 FF FF FF")), modbus::MbapVerdict::bad_length);
}

// ---------------------------------------------------------------------------- raw client

const char* kBox = R"(scene: modbus-box
rooms:
  - {id: box, floor: 0, ceiling: 2.6, outline: [[0,0], [4,0], [4,3], [0,3]]}
stations: [[2.0, 1.5]]
)";

class TlsModbusConformance : public ::testing::Test {
 protected:
  void SetUp() override {
    auto scene = sim::parse_scene(kBox, "modbus-box");
    ASSERT_TRUE(scene.ok()) << scene.error().message;
    mesh_ = sim::build_scene_mesh(*scene);
    world_.set_T_world_base(pose_from_xyz_yaw(2.0, 1.5, 0.0, 0.0));
    sim::TlsUnitSimulatorConfig config;
    config.scanner = scene->scanner;
    config.scanner.horizontal_step_deg = 4.0;
    config.scanner.vertical_step_deg = 4.0;
    auto started = sim::TlsUnitSimulator::start(mesh_, world_, config);
    ASSERT_TRUE(started.ok()) << started.error().message;
    unit_ = std::move(started).value();
    auto socket = TcpSocket::connect("127.0.0.1", unit_->modbus_port(), 1s);
    ASSERT_TRUE(socket.ok()) << socket.error().message;
    socket_ = std::move(socket).value();
  }

  // Sends MBAP(transaction, protocol 0, length, unit 0x01) + pdu and returns the answer's PDU,
  // checking that the MBAP comes back with the same transaction id and a consistent length.
  Bytes request(const std::string& pdu_text, std::uint16_t transaction = 0x0A0B) {
    const Bytes pdu = hex(pdu_text);
    Bytes adu{static_cast<std::uint8_t>(transaction >> 8), static_cast<std::uint8_t>(transaction), 0, 0, 0,
              static_cast<std::uint8_t>(pdu.size() + 1), 0x01};
    adu.insert(adu.end(), pdu.begin(), pdu.end());
    EXPECT_TRUE(socket_.write_all(adu, 1s).ok());
    return answer(transaction);
  }

  Bytes answer(std::uint16_t transaction) {
    std::array<std::uint8_t, modbus::kMbapSize> header{};
    if (!socket_.read_exact(header, 2s).ok()) return {};
    const modbus::Mbap h = modbus::decode_mbap(header);
    EXPECT_EQ(h.transaction, transaction);
    EXPECT_EQ(h.protocol, 0);
    EXPECT_EQ(h.unit, 0x01);
    Bytes pdu(h.pdu_size());
    EXPECT_TRUE(socket_.read_exact(pdu, 2s).ok());
    return pdu;
  }

  std::uint32_t input_u32(int address) {
    const Bytes r = request("04 00 " + byte(address) + " 00 02");
    EXPECT_EQ(r.size(), 6u);
    return r.size() == 6 ? (std::uint32_t{r[2]} << 24) | (std::uint32_t{r[3]} << 16) | (std::uint32_t{r[4]} << 8) | r[5] : 0xFFFFFFFF;
  }
  int input_u16(int address) {
    const Bytes r = request("04 00 " + byte(address) + " 00 01");
    EXPECT_EQ(r.size(), 4u);
    return r.size() == 4 ? (r[2] << 8) | r[3] : -1;
  }
  static std::string byte(int v) {
    char buf[4];
    std::snprintf(buf, sizeof buf, "%02X", v & 0xFF);
    return buf;
  }
  bool wait_state(TlsState wanted) {
    for (int i = 0; i < 2000; ++i) {
      if (input_u16(reg::kState) == static_cast<int>(wanted)) return true;
      std::this_thread::sleep_for(5ms);  // polling an observable of the unit, bounded at 10 s
    }
    return false;
  }

  TriangleMesh mesh_;
  sim::WorldState world_;
  std::unique_ptr<sim::TlsUnitSimulator> unit_;
  TcpSocket socket_;
};

TEST_F(TlsModbusConformance, UnmappedInputRegistersAnswerIllegalDataAddress) {
  EXPECT_EQ(request("04 00 1C 00 01"), hex("84 02"));
  EXPECT_EQ(request("04 00 63 00 01"), hex("84 02"));
  EXPECT_EQ(request("04 00 73 00 01"), hex("84 02"));
  EXPECT_EQ(request("04 00 00 00 73"), hex("84 02"));
  const Bytes status = request("04 00 64 00 0F");
  ASSERT_EQ(status.size(), 2u + 30u);
  EXPECT_EQ(status[0], 0x04);
  EXPECT_EQ(status[1], 30);
}

TEST_F(TlsModbusConformance, EveryUnsupportedFunctionIsAnsweredIllegalFunctionAndTheLinkStays) {
  for (const int fc : {0x02, 0x07, 0x08, 0x0B, 0x0F, 0x11, 0x16, 0x17, 0x2B, 0x41, 0x80, 0xC3, 0xFF}) {
    const std::string pdu = byte(fc) + " 00 00 00 01 00 00 00 00";  // bodies of any shape
    EXPECT_EQ(request(pdu), Bytes({static_cast<std::uint8_t>(fc | 0x80), 0x01})) << "function " << fc;
  }
  // 0x16 (mask write) and 0x17 (read/write) are refused, so the program is unchanged.
  EXPECT_EQ(request("16 00 00 00 00 FF FF"), hex("96 01"));
  EXPECT_EQ(request("17 00 00 00 01 00 00 00 01 02 00 01"), hex("97 01"));
  const Bytes program = request("03 00 00 00 01");
  ASSERT_EQ(program.size(), 4u);
  EXPECT_EQ((program[2] << 8) | program[3], 4000);  // 4 deg as configured, in 0.001 deg
}

TEST_F(TlsModbusConformance, BadQuantitiesValuesAndLengthsAnswerIllegalDataValue) {
  EXPECT_EQ(request("03 00 00 00 00"), hex("83 03"));
  EXPECT_EQ(request("04 00 64 00 7E"), hex("84 03"));
  EXPECT_EQ(request("05 00 00 12 34"), hex("85 03"));
  EXPECT_EQ(request("03 00 00 00 01 00"), hex("83 03"));  // framed by the MBAP length: the extra byte is not the next request
  EXPECT_EQ(request("10 00 00 00 02 03 00 C8 00"), hex("90 03"));
  EXPECT_EQ(request("03 00 00 00 01").size(), 4u);  // and the link is still in step
}

TEST_F(TlsModbusConformance, TheMbapHeaderIsChecked) {
  // Protocol id 1 is not Modbus: discarded, unanswered; the next request is answered in turn.
  EXPECT_TRUE(socket_.write_all(hex("00 07 00 01 00 06 01 04 00 64 00 01"), 1s).ok());
  EXPECT_EQ(request("04 00 64 00 01", 0x0008).size(), 4u);
  // A length that cannot frame a request closes the connection.
  EXPECT_TRUE(socket_.write_all(hex("00 09 00 00 00 01 01"), 1s).ok());
  std::array<std::uint8_t, 1> any{};
  EXPECT_FALSE(socket_.read_exact(any, 2s).ok());
  auto again = TcpSocket::connect("127.0.0.1", unit_->modbus_port(), 1s);
  ASSERT_TRUE(again.ok());
  socket_ = std::move(again).value();
  EXPECT_TRUE(socket_.write_all(hex("00 0A 00 00 01 00 01"), 1s).ok());  // 256 > 254
  EXPECT_FALSE(socket_.read_exact(any, 2s).ok());
}

TEST_F(TlsModbusConformance, AbortResetsTheCountsAlsoAfterAFinishedScan) {
  EXPECT_EQ(request("05 00 00 FF 00"), hex("05 00 00 FF 00"));  // start
  ASSERT_TRUE(wait_state(TlsState::transferring));
  EXPECT_GT(input_u32(reg::kPointCount), 0u);
  EXPECT_GT(input_u32(reg::kBlockCount), 0u);
  EXPECT_EQ(request("05 00 01 FF 00"), hex("05 00 01 FF 00"));  // abort after the scan finished
  EXPECT_EQ(input_u16(reg::kState), static_cast<int>(TlsState::idle));
  EXPECT_EQ(input_u16(reg::kErrorCode), static_cast<int>(TlsErrorCode::aborted));
  EXPECT_EQ(input_u32(reg::kPointCount), 0u);
  EXPECT_EQ(input_u32(reg::kBlockCount), 0u);
  EXPECT_EQ(input_u16(reg::kProgress), 0);
  // Coils are triggers: they read back 0.
  EXPECT_EQ(request("01 00 00 00 02"), hex("01 01 00"));
}

}  // namespace
}  // namespace tlsbim::dev::tls
