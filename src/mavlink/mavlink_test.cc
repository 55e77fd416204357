// MAVLink v2 framing against the specification and against 24 frames an
// independent implementation (pymavlink) encoded: ../shared/mavlink.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "retrace/mavlink/frame.h"
#include "retrace/mavlink/messages.h"

namespace retrace::mavlink {
namespace {

namespace fs = std::filesystem;

template <class T>
const char* WireTypeName() {
  if constexpr (std::is_same_v<T, std::uint8_t>) return "uint8_t";
  if constexpr (std::is_same_v<T, std::int8_t>) return "int8_t";
  if constexpr (std::is_same_v<T, std::uint16_t>) return "uint16_t";
  if constexpr (std::is_same_v<T, std::int16_t>) return "int16_t";
  if constexpr (std::is_same_v<T, std::uint32_t>) return "uint32_t";
  if constexpr (std::is_same_v<T, std::int32_t>) return "int32_t";
  if constexpr (std::is_same_v<T, std::uint64_t>) return "uint64_t";
  if constexpr (std::is_same_v<T, std::int64_t>) return "int64_t";
  if constexpr (std::is_same_v<T, float>) return "float";
  if constexpr (std::is_same_v<T, double>) return "double";
}

// CRC_EXTRA as the specification defines it, from a message's Fields():
// "NAME ", then "type name " per base field in wire order (an array's
// length as one more byte); the CRC folded to 8 bits.
class CrcExtraVisitor {
 public:
  explicit CrcExtraVisitor(const char* name) { Text(std::string(name) + " "); }
  template <class T>
  void operator()(const char* name, const T&) {
    if (extensions_) return;
    if constexpr (detail::kIsArray<T>) {
      Text(std::string(WireTypeName<typename T::value_type>()) + " " + name + " ");
      crc_.Add(static_cast<std::uint8_t>(std::tuple_size_v<T>));
    } else {
      Text(std::string(WireTypeName<T>()) + " " + name + " ");
    }
  }
  void Extensions() { extensions_ = true; }
  std::uint8_t value() const { return static_cast<std::uint8_t>((crc_.value() & 0xFF) ^ (crc_.value() >> 8)); }

 private:
  void Text(const std::string& text) { crc_.Add(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()); }
  Crc16 crc_;
  bool extensions_ = false;
};

// Sets fields from a vector's "fields" object; every field the vector names
// must exist.
class JsonSetter {
 public:
  explicit JsonSetter(const nlohmann::json& fields) : fields_(fields) {}
  template <class T>
  void operator()(const char* name, T& value) {
    if (!fields_.contains(name)) return;
    ++set_;
    if constexpr (detail::kIsArray<T>) {
      for (std::size_t i = 0; i < value.size(); ++i)
        value[i] = fields_[name].at(i).template get<typename T::value_type>();
    } else {
      value = fields_[name].template get<T>();
    }
  }
  void Extensions() {}
  int set() const { return set_; }

 private:
  const nlohmann::json& fields_;
  int set_ = 0;
};

// Compares decoded fields with a vector's, float32 for float fields as the
// reference rounded them; fields the vector leaves out must be zero.
class JsonChecker {
 public:
  JsonChecker(const nlohmann::json& fields, std::string vector) : fields_(fields), vector_(std::move(vector)) {}
  template <class T>
  void operator()(const char* name, const T& value) {
    if constexpr (detail::kIsArray<T>) {
      for (std::size_t i = 0; i < value.size(); ++i) {
        const auto want = fields_.contains(name) ? fields_[name].at(i).template get<typename T::value_type>()
                                                 : typename T::value_type{};
        EXPECT_EQ(value[i], want) << vector_ << ": " << name << "[" << i << "]";
      }
    } else {
      const T want = fields_.contains(name) ? fields_[name].template get<T>() : T{};
      EXPECT_EQ(value, want) << vector_ << ": " << name;
    }
  }
  void Extensions() {}

 private:
  const nlohmann::json& fields_;
  std::string vector_;
};

class PayloadSize {
 public:
  template <class T>
  void operator()(const char*, const T&) {
    bytes += sizeof(T);
  }
  void Extensions() {}
  std::size_t bytes = 0;
};

std::vector<std::uint8_t> FromHex(const std::string& hex) {
  std::vector<std::uint8_t> bytes;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
    bytes.push_back(static_cast<std::uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  }
  return bytes;
}

std::string ToHex(const std::vector<std::uint8_t>& bytes) {
  std::string hex;
  char two[3];
  for (std::uint8_t b : bytes) {
    std::snprintf(two, sizeof two, "%02x", b);
    hex += two;
  }
  return hex;
}

std::optional<fs::path> ReferenceDir() {
  const fs::path dir = RETRACE_MAVLINK_REFERENCE_DIR;
  if (fs::exists(dir / "vectors.json")) return dir;
  return std::nullopt;
}

std::vector<Frame> ParseAll(const std::vector<std::uint8_t>& bytes, Parser* parser) {
  std::vector<Frame> frames;
  parser->Feed(bytes.data(), bytes.size(), &frames);
  return frames;
}

// Calls `f.template operator()<M>()` for each message type.
template <class F, class... M>
void ForEachMessage(F&& f, TypeList<M...>) {
  (f.template operator()<M>(), ...);
}

TEST(MavlinkCrc, MatchesTheCheckValueOfCrc16Mcrf4xx) {
  Crc16 crc;
  const std::string check = "123456789";
  crc.Add(reinterpret_cast<const std::uint8_t*>(check.data()), check.size());
  EXPECT_EQ(crc.value(), 0x6F91);
}

// The wire order and types of every message, checked through CRC_EXTRA (a
// field out of order or of another type changes it) and the full length.
TEST(MavlinkMessages, FieldsGiveTheDefinitionsCrcExtraAndLength) {
  std::map<std::string, int> table;
  if (auto dir = ReferenceDir()) {
    std::ifstream in(*dir / "crc_extra.tsv");
    std::string name, header;
    int id, extra;
    std::getline(in, header);
    while (in >> name >> id >> extra) table[name] = extra;
  }
  ForEachMessage(
      [&]<class M>() {
        CrcExtraVisitor crc(M::kInfo.name);
        PayloadSize size;
        M message;
        M::Fields(message, crc);
        M::Fields(message, size);
        EXPECT_EQ(crc.value(), M::kInfo.crc_extra) << M::kInfo.name;
        EXPECT_EQ(size.bytes, M::kInfo.payload_bytes) << M::kInfo.name;
        if (!table.empty()) {
          EXPECT_EQ(table.at(M::kInfo.name), M::kInfo.crc_extra) << M::kInfo.name;
        }
        EXPECT_EQ(FindMessage(M::kInfo.id), &M::kInfo);
      },
      MessageTypes{});
  EXPECT_EQ(FindMessage(12345), nullptr);
}

// Every golden frame, byte for byte: encoded from its fields, and decoded
// back to them.
TEST(MavlinkVectors, EveryGoldenFrameEncodesAndDecodesByteForByte) {
  const auto dir = ReferenceDir();
  if (!dir) GTEST_SKIP() << "no ../shared/mavlink/vectors.json (" << RETRACE_MAVLINK_REFERENCE_DIR << ")";
  std::ifstream in(*dir / "vectors.json");
  const nlohmann::json vectors = nlohmann::json::parse(in);
  ASSERT_EQ(vectors.size(), 24u);
  int checked = 0;
  for (const nlohmann::json& v : vectors) {
    const std::string name = v["name"];
    bool known = false;
    ForEachMessage(
        [&]<class M>() {
          if (v["message"] != M::kInfo.name) return;
          known = true;
          M message;
          JsonSetter setter(v["fields"]);
          M::Fields(message, setter);
          EXPECT_EQ(setter.set(), static_cast<int>(v["fields"].size())) << name << ": a field the struct lacks";
          const FrameHeader header{v["seq"].get<std::uint8_t>(), v["sysid"].get<std::uint8_t>(),
                                   v["compid"].get<std::uint8_t>()};
          EXPECT_EQ(ToHex(Encode(message, header)), v["hex"].get<std::string>()) << name;
          Parser parser(FindMessage);
          const std::vector<Frame> frames = ParseAll(FromHex(v["hex"]), &parser);
          ASSERT_EQ(frames.size(), 1u) << name;
          EXPECT_EQ(frames[0].msgid, v["msgid"].get<std::uint32_t>()) << name;
          EXPECT_EQ(frames[0].header.seq, header.seq) << name;
          EXPECT_EQ(frames[0].header.sysid, header.sysid) << name;
          EXPECT_EQ(frames[0].header.compid, header.compid) << name;
          M decoded;
          ASSERT_TRUE(Decode(frames[0], &decoded)) << name;
          JsonChecker checker(v["fields"], name);
          M::Fields(decoded, checker);
          ++checked;
        },
        MessageTypes{});
    EXPECT_TRUE(known) << name << ": " << v["message"] << " is not in MessageTypes";
  }
  EXPECT_EQ(checked, 24);
}

std::vector<std::uint8_t> HeartbeatFrame(std::uint8_t seq) {
  Heartbeat heartbeat;
  heartbeat.type = kMavTypeOnboardController;
  heartbeat.autopilot = kMavAutopilotInvalid;
  heartbeat.system_status = kMavStateActive;
  return Encode(heartbeat, {seq, 1, 191});
}

// A MAVLink 1 heartbeat: FE len seq sysid compid msgid payload crc.
std::vector<std::uint8_t> V1Heartbeat() {
  std::vector<std::uint8_t> frame = {kMagicV1, 9, 7, 1, 1, 0, 0, 0, 0, 0, 2, 3, 81, 4, 3};
  Crc16 crc;
  crc.Add(frame.data() + 1, frame.size() - 1);
  crc.Add(Heartbeat::kInfo.crc_extra);
  frame.push_back(static_cast<std::uint8_t>(crc.value() & 0xFF));
  frame.push_back(static_cast<std::uint8_t>(crc.value() >> 8));
  return frame;
}

TEST(MavlinkParser, ResynchronisesOnGarbageAndSkipsV1FramesWhole) {
  std::vector<std::uint8_t> stream = {0x00, 0x13, kMagicV2, 0x40, kMagicV1, 0x07};  // noise, with stray magics
  const auto a = HeartbeatFrame(1), b = HeartbeatFrame(2), v1 = V1Heartbeat();
  stream.insert(stream.end(), a.begin(), a.end());
  stream.insert(stream.end(), v1.begin(), v1.end());
  stream.insert(stream.end(), {kMagicV1, 0x02});  // a stray v1 magic right before a frame
  stream.insert(stream.end(), b.begin(), b.end());
  // Fed whole, and byte by byte: the same two frames.
  for (std::size_t chunk : {stream.size(), std::size_t{1}, std::size_t{5}}) {
    Parser parser(FindMessage);
    std::vector<Frame> frames;
    for (std::size_t at = 0; at < stream.size(); at += chunk) {
      parser.Feed(stream.data() + at, std::min(chunk, stream.size() - at), &frames);
    }
    ASSERT_EQ(frames.size(), 2u) << "chunk " << chunk;
    EXPECT_EQ(frames[0].header.seq, 1);
    EXPECT_EQ(frames[1].header.seq, 2);
    EXPECT_EQ(parser.counters().v1_frames, 1u);
    EXPECT_EQ(parser.counters().frames, 2u);
  }
}

TEST(MavlinkParser, DropsBadChecksumsUnknownMessagesSignedFramesAndUnknownFlags) {
  auto bad = HeartbeatFrame(1);
  bad[12] ^= 0x01;  // a payload bit
  auto unknown = HeartbeatFrame(2);
  unknown[7] = 0x39;  // msgid 12345 + the checksum no longer matters: skipped on its length
  unknown[8] = 0x30;
  auto flagged = HeartbeatFrame(3);
  flagged[2] = 0x02;  // an incompat flag retrace does not know
  auto signed_frame = HeartbeatFrame(4);
  signed_frame[2] = kIncompatSigned;
  {
    Crc16 crc;  // a valid checksum over the signed header, then 13 signature bytes
    crc.Add(signed_frame.data() + 1, signed_frame.size() - 3);
    crc.Add(Heartbeat::kInfo.crc_extra);
    signed_frame[signed_frame.size() - 2] = static_cast<std::uint8_t>(crc.value() & 0xFF);
    signed_frame[signed_frame.size() - 1] = static_cast<std::uint8_t>(crc.value() >> 8);
    signed_frame.insert(signed_frame.end(), kSignatureBytes, 0xAB);
  }
  const auto good = HeartbeatFrame(5);
  std::vector<std::uint8_t> stream;
  for (const auto& f : {bad, unknown, flagged, signed_frame, good}) stream.insert(stream.end(), f.begin(), f.end());
  Parser parser(FindMessage);
  const std::vector<Frame> frames = ParseAll(stream, &parser);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].header.seq, 5);
  EXPECT_EQ(parser.counters().bad_checksums, 1u);
  EXPECT_EQ(parser.counters().unknown_messages, 1u);
  EXPECT_EQ(parser.counters().unsupported_flags, 1u);
  EXPECT_EQ(parser.counters().signed_frames, 1u);
}

TEST(MavlinkParser, ZeroFillsATruncatedPayloadAndIgnoresExtraBytes) {
  CommandAck ack;
  ack.command = kCmdComponentArmDisarm;  // result 0 and no extensions: two bytes on the wire
  const auto frame = Encode(ack, {9, 1, 1});
  EXPECT_EQ(frame[1], 2);
  Parser parser(FindMessage);
  auto frames = ParseAll(frame, &parser);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].payload.size(), CommandAck::kInfo.payload_bytes);
  CommandAck decoded;
  ASSERT_TRUE(Decode(frames[0], &decoded));
  EXPECT_EQ(decoded.command, kCmdComponentArmDisarm);
  Heartbeat other;
  EXPECT_FALSE(Decode(frames[0], &other)) << "a frame decodes only as its own message";

  // A newer definition's longer payload: the known part is read.
  std::vector<std::uint8_t> longer = EncodePayload(ack);
  longer.resize(longer.size() + 5, 0x55);
  const MessageInfo wider{"COMMAND_ACK", CommandAck::kInfo.id, CommandAck::kInfo.crc_extra,
                          static_cast<std::uint8_t>(longer.size())};
  frames = ParseAll(EncodeFrame(wider, {10, 1, 1}, longer), &parser);
  ASSERT_EQ(frames.size(), 1u);
  ASSERT_TRUE(Decode(frames[0], &decoded));
  EXPECT_EQ(decoded.command, kCmdComponentArmDisarm);
}

TEST(MavlinkParser, KeepsNoMoreThanAFrameBetweenFeeds) {
  Parser parser(FindMessage);
  std::vector<Frame> frames;
  std::vector<std::uint8_t> noise(100000, 0x5A);
  noise[500] = kMagicV2;  // a header claiming 255 bytes, never completed
  noise[501] = 255;
  parser.Feed(noise.data(), noise.size(), &frames);
  EXPECT_TRUE(frames.empty());
  const auto good = HeartbeatFrame(7);
  parser.Feed(good.data(), good.size(), &frames);
  ASSERT_EQ(frames.size(), 1u) << "a garbage header costs at most its own length";
  EXPECT_EQ(frames[0].header.seq, 7);
}

}  // namespace
}  // namespace retrace::mavlink
