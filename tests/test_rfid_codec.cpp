// FEIG ISO-Host codec, byte for byte. Expected frames: the documented inventory request
// `07 FF B0 01 00 1C 56`, CRC-16/MCRF4XX's catalogue check value, and frames laid out per
// docs/devices/rfid-iso-host.md whose CRCs were computed by an independent script.
#include <gtest/gtest.h>

#include "hex_bytes.hpp"

#include <sstream>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/rfid/iso_host_commands.hpp"

namespace tlsbim::dev::rfid {
namespace {

using test::hex;

Bytes encoded(const Frame& f) {
  auto r = encode_frame(f);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? *r : Bytes{};
}

TEST(RfidCrc, CatalogueCheckValue) {
  const std::string digits = "123456789";  // CRC-16/MCRF4XX: reflected 0x1021, init 0xFFFF
  const Bytes b(digits.begin(), digits.end());
  EXPECT_EQ(crc16(b), 0x6F91);
}

TEST(RfidCrc, DocumentedInventoryRequest) {
  EXPECT_EQ(crc16(hex("07 FF B0 01 00")), 0x561C);  // sent LSB first: 1C 56
}

TEST(RfidCodec, InventoryRequestsByteForByte) {
  EXPECT_EQ(encoded(make_inventory_request({}, 0xFF, FrameKind::standard)), hex("07 FF B0 01 00 1C 56"));
  EXPECT_EQ(encoded(make_inventory_request({true, std::nullopt}, 0xFF, FrameKind::standard)), hex("07 FF B0 01 80 14 D2"));
  EXPECT_EQ(encoded(make_inventory_request({false, 0x01}, 0xFF, FrameKind::standard)), hex("08 FF B0 01 10 01 2A 63"));
  EXPECT_EQ(encoded(make_inventory_request({true, 0x01}, 0xFF, FrameKind::standard)), hex("08 FF B0 01 90 01 E6 EF"));
  EXPECT_EQ(encoded(make_inventory_request({false, 0x01}, 0xFF, FrameKind::advanced)), hex("02 00 0A FF B0 01 10 01 EF 14"));
}

TEST(RfidCodec, ReaderInfoRequestsByteForByte) {
  EXPECT_EQ(encoded(make_reader_info_request(0xFF, FrameKind::standard)), hex("06 FF 66 00 CD BF"));
  EXPECT_EQ(encoded(make_reader_info_request(0xFF, FrameKind::advanced)), hex("02 00 08 FF 66 00 88 12"));
}

TEST(RfidCodec, DecodesTheDocumentedRequest) {
  auto f = decode_frame(hex("07 FF B0 01 00 1C 56"));
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_EQ(f->kind, FrameKind::standard);
  EXPECT_EQ(f->address, 0xFF);
  EXPECT_EQ(f->command, 0xB0);
  EXPECT_EQ(f->payload, hex("01 00"));
  auto a = decode_frame(hex("02 00 0A FF B0 01 10 01 EF 14"));
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->kind, FrameKind::advanced);
  EXPECT_EQ(a->payload, hex("01 10 01"));
}

TEST(RfidCodec, DeclaredSize) {
  EXPECT_FALSE(declared_frame_size(Bytes{}).has_value());
  EXPECT_EQ(declared_frame_size(hex("07")), 7u);
  EXPECT_FALSE(declared_frame_size(hex("02 01")).has_value());
  EXPECT_EQ(declared_frame_size(hex("02 01 2C")), 300u);
}

TEST(RfidCodec, RejectsBrokenFrames) {
  const auto bad = [](const std::string& bytes, const std::string& words) {
    auto f = decode_frame(hex(bytes));
    ASSERT_FALSE(f.ok()) << bytes;
    EXPECT_EQ(f.error().code, make_error_code(DeviceErrc::bad_frame));
    EXPECT_NE(f.error().message.find(words), std::string::npos) << f.error().message;
  };
  bad("07 FF B0 01 00 1C 57", "CRC mismatch");
  bad("07 FF B0 01 00 1C", "truncated: 6 of 7");
  bad("07 FF B0 01 00 1C 56 00", "1 stray bytes");
  bad("03 FF B0", "below the minimum 5");
  bad("02 00", "truncated in its header");
  bad("02 00 0A FF B0 01 10 01 EF 15", "CRC mismatch");
}

TEST(RfidCodec, StandardFrameLimit) {
  Frame f{FrameKind::standard, 0xFF, 0xB0, Bytes(250, 0x00)};
  EXPECT_TRUE(encode_frame(f).ok());
  f.payload.push_back(0);
  EXPECT_FALSE(encode_frame(f).ok());
  f.kind = FrameKind::advanced;
  auto big = encode_frame(f);
  ASSERT_TRUE(big.ok());
  EXPECT_EQ(big->size(), 258u);
  EXPECT_TRUE(decode_frame(*big).ok());
}

TEST(RfidCommands, InventoryResponseIso15693Layout) {
  auto f = decode_frame(hex("11 00 B0 00 01 03 00 E0 04 01 00 12 34 56 78 D8 35"));
  ASSERT_TRUE(f.ok()) << f.error().message;
  auto page = parse_inventory_response(*f, false);
  ASSERT_TRUE(page.ok()) << page.error().message;
  EXPECT_EQ(page->status, status::ok);
  ASSERT_EQ(page->transponders.size(), 1u);
  EXPECT_EQ(page->transponders[0].tr_type, kTrTypeIso15693);
  EXPECT_EQ(page->transponders[0].id, hex("E0 04 01 00 12 34 56 78"));
  // and back, byte for byte
  EXPECT_EQ(encoded(Frame{FrameKind::standard, 0x00, kCmdIsoHost, encode_inventory_payload(*page, false)}),
            hex("11 00 B0 00 01 03 00 E0 04 01 00 12 34 56 78 D8 35"));
}

TEST(RfidCommands, InventoryResponseEpcWithAntennaAndMore) {
  const Bytes wire = hex("1E 00 B0 94 01 01 84 00 0C E2 80 11 70 00 00 02 0A 1B 2C 3D 41 01 01 41 00 00 00 00 FA BF");
  auto f = decode_frame(wire);
  ASSERT_TRUE(f.ok()) << f.error().message;
  auto page = parse_inventory_response(*f, true);
  ASSERT_TRUE(page.ok()) << page.error().message;
  EXPECT_EQ(page->status, status::more_data);
  ASSERT_EQ(page->transponders.size(), 1u);
  const auto& t = page->transponders[0];
  EXPECT_EQ(t.tr_type, kTrTypeEpcGen2);
  EXPECT_EQ(t.id, hex("E2 80 11 70 00 00 02 0A 1B 2C 3D 41"));
  ASSERT_EQ(t.antennas.size(), 1u);
  EXPECT_EQ(t.antennas[0].antenna, 1);
  EXPECT_EQ(t.antennas[0].rssi, 0x41);  // -65 dBm
  EXPECT_EQ(encoded(Frame{FrameKind::standard, 0x00, kCmdIsoHost, encode_inventory_payload(*page, true)}), wire);
}

TEST(RfidCommands, NoTransponderAndCutDataSets) {
  auto none = decode_frame(hex("06 00 B0 01 5C 63"));
  ASSERT_TRUE(none.ok());
  auto page = parse_inventory_response(*none, true);
  ASSERT_TRUE(page.ok());
  EXPECT_EQ(page->status, status::no_transponder);
  EXPECT_TRUE(page->transponders.empty());
  Frame cut{FrameKind::standard, 0, kCmdIsoHost, hex("00 02 01 84 00 0C E2 80")};
  auto r = parse_inventory_response(cut, true);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, make_error_code(DeviceErrc::protocol));
  EXPECT_NE(r.error().message.find("data set 0"), std::string::npos) << r.error().message;
}

TEST(RfidCommands, ReaderInfoResponse) {
  const Bytes wire = hex("11 00 66 00 03 10 00 4C 80 00 10 04 00 04 00 00 B7");
  auto f = decode_frame(wire);
  ASSERT_TRUE(f.ok()) << f.error().message;
  auto info = parse_reader_info_response(*f);
  ASSERT_TRUE(info.ok()) << info.error().message;
  EXPECT_EQ(info->sw_rev, 0x0310);
  EXPECT_EQ(info->hw_type, 0x4C);
  EXPECT_EQ(info->sw_type, 0x80);
  EXPECT_EQ(info->tr_type, 0x0010);
  EXPECT_EQ(info->rx_buf, 1024);
  EXPECT_EQ(info->tx_buf, 1024);
  EXPECT_EQ(encoded(Frame{FrameKind::standard, 0x00, kCmdReaderInfo, encode_reader_info_payload(*info)}), wire);
  Frame refused{FrameKind::standard, 0, kCmdReaderInfo, {status::length_error}};
  auto r = parse_reader_info_response(refused);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("0x81 length error"), std::string::npos) << r.error().message;
}

TEST(RfidCommands, StatusNames) {
  EXPECT_EQ(status_name(0x00), "0x00 OK");
  EXPECT_EQ(status_name(0x01), "0x01 no transponder");
  EXPECT_EQ(status_name(0x02), "0x02 data false (CRC error)");
  EXPECT_EQ(status_name(0x81), "0x81 length error");
  EXPECT_EQ(status_name(0x94), "0x94 more data");
  EXPECT_EQ(status_name(0xEE), "0xEE unknown status");
}

}  // namespace
}  // namespace tlsbim::dev::rfid
