#pragma once

// The MAVLink messages retrace's vehicle link sends and reads, from
// common.xml (../shared/mavlink/, mavlink/mavlink de1e078). Each lists its
// fields once, in wire order, through Fields(): base fields sorted by
// element size, largest first, ties in XML order; then the extension fields
// in XML order. That one list serves the encoder, the decoder, the CRC_EXTRA
// check (mavlink_test.cc recomputes every kInfo.crc_extra from it) and the
// golden-frame tests.
//
// Adding a message: copy its fields from common.xml into a struct here in
// wire order (the test's CRC_EXTRA check fails if the order is wrong), give
// it kInfo (name, id, crc_extra from crc_extra.tsv, full payload length),
// and add it to MessageTypes at the bottom; FindMessage then knows it.

#include <array>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#include "retrace/mavlink/frame.h"

namespace retrace::mavlink {

// Enum values used by the link and the simulated autopilot (common.xml,
// minimal.xml).
inline constexpr std::uint8_t kMavTypeQuadrotor = 2;
inline constexpr std::uint8_t kMavTypeGcs = 6;
inline constexpr std::uint8_t kMavTypeOnboardController = 18;
inline constexpr std::uint8_t kMavAutopilotArduPilotMega = 3;
inline constexpr std::uint8_t kMavAutopilotInvalid = 8;
inline constexpr std::uint8_t kMavAutopilotPx4 = 12;
inline constexpr std::uint8_t kMavStateStandby = 3;
inline constexpr std::uint8_t kMavStateActive = 4;
inline constexpr std::uint8_t kMavResultAccepted = 0;
inline constexpr std::uint8_t kMavResultTemporarilyRejected = 1;
inline constexpr std::uint8_t kMavResultDenied = 2;
inline constexpr std::uint8_t kMavResultUnsupported = 3;
inline constexpr std::uint8_t kMavResultFailed = 4;
inline constexpr std::uint8_t kMavResultInProgress = 5;
inline constexpr std::uint8_t kMavResultCancelled = 6;
inline constexpr std::uint8_t kMavSensorRotationPitch270 = 25;  // facing down
inline constexpr std::uint8_t kModeFlagSafetyArmed = 128;
inline constexpr std::uint8_t kModeFlagCustomModeEnabled = 1;
inline constexpr std::uint8_t kFrameBodyNed = 8;
inline constexpr std::uint8_t kFrameBodyOffsetNed = 9;  // ArduCopter's older name for it
inline constexpr std::uint16_t kCmdNavTakeoff = 22;
inline constexpr std::uint16_t kCmdDoSetMode = 176;
inline constexpr std::uint16_t kCmdComponentArmDisarm = 400;
// SET_POSITION_TARGET_LOCAL_NED type_mask: velocity and yaw rate only.
inline constexpr std::uint16_t kTypeMaskVelocityYawRate = 0x05C7;

struct Heartbeat {
  static constexpr MessageInfo kInfo{"HEARTBEAT", 0, 50, 9};
  std::uint32_t custom_mode = 0;
  std::uint8_t type = 0;
  std::uint8_t autopilot = 0;
  std::uint8_t base_mode = 0;
  std::uint8_t system_status = 0;
  std::uint8_t mavlink_version = 3;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("custom_mode", m.custom_mode);
    v("type", m.type);
    v("autopilot", m.autopilot);
    v("base_mode", m.base_mode);
    v("system_status", m.system_status);
    v("mavlink_version", m.mavlink_version);
  }
};

struct SysStatus {
  static constexpr MessageInfo kInfo{"SYS_STATUS", 1, 124, 43};
  std::uint32_t onboard_control_sensors_present = 0;
  std::uint32_t onboard_control_sensors_enabled = 0;
  std::uint32_t onboard_control_sensors_health = 0;
  std::uint16_t load = 0;
  std::uint16_t voltage_battery = 0;
  std::int16_t current_battery = 0;
  std::uint16_t drop_rate_comm = 0;
  std::uint16_t errors_comm = 0;
  std::uint16_t errors_count1 = 0;
  std::uint16_t errors_count2 = 0;
  std::uint16_t errors_count3 = 0;
  std::uint16_t errors_count4 = 0;
  std::int8_t battery_remaining = 0;
  std::uint32_t onboard_control_sensors_present_extended = 0;
  std::uint32_t onboard_control_sensors_enabled_extended = 0;
  std::uint32_t onboard_control_sensors_health_extended = 0;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("onboard_control_sensors_present", m.onboard_control_sensors_present);
    v("onboard_control_sensors_enabled", m.onboard_control_sensors_enabled);
    v("onboard_control_sensors_health", m.onboard_control_sensors_health);
    v("load", m.load);
    v("voltage_battery", m.voltage_battery);
    v("current_battery", m.current_battery);
    v("drop_rate_comm", m.drop_rate_comm);
    v("errors_comm", m.errors_comm);
    v("errors_count1", m.errors_count1);
    v("errors_count2", m.errors_count2);
    v("errors_count3", m.errors_count3);
    v("errors_count4", m.errors_count4);
    v("battery_remaining", m.battery_remaining);
    v.Extensions();
    v("onboard_control_sensors_present_extended", m.onboard_control_sensors_present_extended);
    v("onboard_control_sensors_enabled_extended", m.onboard_control_sensors_enabled_extended);
    v("onboard_control_sensors_health_extended", m.onboard_control_sensors_health_extended);
  }
};

struct Attitude {
  static constexpr MessageInfo kInfo{"ATTITUDE", 30, 39, 28};
  std::uint32_t time_boot_ms = 0;
  float roll = 0, pitch = 0, yaw = 0;                 // rad; yaw clockwise from north
  float rollspeed = 0, pitchspeed = 0, yawspeed = 0;  // rad/s
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("time_boot_ms", m.time_boot_ms);
    v("roll", m.roll);
    v("pitch", m.pitch);
    v("yaw", m.yaw);
    v("rollspeed", m.rollspeed);
    v("pitchspeed", m.pitchspeed);
    v("yawspeed", m.yawspeed);
  }
};

struct LocalPositionNed {
  static constexpr MessageInfo kInfo{"LOCAL_POSITION_NED", 32, 185, 28};
  std::uint32_t time_boot_ms = 0;
  float x = 0, y = 0, z = 0;     // m, NED: z is down
  float vx = 0, vy = 0, vz = 0;  // m/s
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("time_boot_ms", m.time_boot_ms);
    v("x", m.x);
    v("y", m.y);
    v("z", m.z);
    v("vx", m.vx);
    v("vy", m.vy);
    v("vz", m.vz);
  }
};

struct GlobalPositionInt {
  static constexpr MessageInfo kInfo{"GLOBAL_POSITION_INT", 33, 104, 28};
  std::uint32_t time_boot_ms = 0;
  std::int32_t lat = 0, lon = 0;           // degE7
  std::int32_t alt = 0, relative_alt = 0;  // mm
  std::int16_t vx = 0, vy = 0, vz = 0;     // cm/s
  std::uint16_t hdg = 0;                   // cdeg, UINT16_MAX unknown
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("time_boot_ms", m.time_boot_ms);
    v("lat", m.lat);
    v("lon", m.lon);
    v("alt", m.alt);
    v("relative_alt", m.relative_alt);
    v("vx", m.vx);
    v("vy", m.vy);
    v("vz", m.vz);
    v("hdg", m.hdg);
  }
};

struct VfrHud {
  static constexpr MessageInfo kInfo{"VFR_HUD", 74, 20, 20};
  float airspeed = 0, groundspeed = 0, alt = 0, climb = 0;
  std::int16_t heading = 0;    // deg
  std::uint16_t throttle = 0;  // %
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("airspeed", m.airspeed);
    v("groundspeed", m.groundspeed);
    v("alt", m.alt);
    v("climb", m.climb);
    v("heading", m.heading);
    v("throttle", m.throttle);
  }
};

struct CommandLong {
  static constexpr MessageInfo kInfo{"COMMAND_LONG", 76, 152, 33};
  float param1 = 0, param2 = 0, param3 = 0, param4 = 0, param5 = 0, param6 = 0, param7 = 0;
  std::uint16_t command = 0;
  std::uint8_t target_system = 0, target_component = 0, confirmation = 0;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("param1", m.param1);
    v("param2", m.param2);
    v("param3", m.param3);
    v("param4", m.param4);
    v("param5", m.param5);
    v("param6", m.param6);
    v("param7", m.param7);
    v("command", m.command);
    v("target_system", m.target_system);
    v("target_component", m.target_component);
    v("confirmation", m.confirmation);
  }
};

struct CommandAck {
  static constexpr MessageInfo kInfo{"COMMAND_ACK", 77, 143, 10};
  std::uint16_t command = 0;
  std::uint8_t result = 0;  // MAV_RESULT: 0 accepted
  std::uint8_t progress = 0;
  std::int32_t result_param2 = 0;
  std::uint8_t target_system = 0, target_component = 0;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("command", m.command);
    v("result", m.result);
    v.Extensions();
    v("progress", m.progress);
    v("result_param2", m.result_param2);
    v("target_system", m.target_system);
    v("target_component", m.target_component);
  }
};

struct SetPositionTargetLocalNed {
  static constexpr MessageInfo kInfo{"SET_POSITION_TARGET_LOCAL_NED", 84, 143, 53};
  std::uint32_t time_boot_ms = 0;
  float x = 0, y = 0, z = 0;
  float vx = 0, vy = 0, vz = 0;  // m/s; in MAV_FRAME_BODY_NED forward, right, down
  float afx = 0, afy = 0, afz = 0;
  float yaw = 0, yaw_rate = 0;  // rad, rad/s; positive turns the nose right
  std::uint16_t type_mask = 0;
  std::uint8_t target_system = 0, target_component = 0, coordinate_frame = 0;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("time_boot_ms", m.time_boot_ms);
    v("x", m.x);
    v("y", m.y);
    v("z", m.z);
    v("vx", m.vx);
    v("vy", m.vy);
    v("vz", m.vz);
    v("afx", m.afx);
    v("afy", m.afy);
    v("afz", m.afz);
    v("yaw", m.yaw);
    v("yaw_rate", m.yaw_rate);
    v("type_mask", m.type_mask);
    v("target_system", m.target_system);
    v("target_component", m.target_component);
    v("coordinate_frame", m.coordinate_frame);
  }
};

struct DistanceSensor {
  static constexpr MessageInfo kInfo{"DISTANCE_SENSOR", 132, 85, 39};
  std::uint32_t time_boot_ms = 0;
  std::uint16_t min_distance = 0, max_distance = 0, current_distance = 0;  // cm
  std::uint8_t type = 0, id = 0, orientation = 0, covariance = 0;          // orientation 25: pitch 270, facing down
  float horizontal_fov = 0, vertical_fov = 0;
  std::array<float, 4> quaternion{};
  std::uint8_t signal_quality = 0;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("time_boot_ms", m.time_boot_ms);
    v("min_distance", m.min_distance);
    v("max_distance", m.max_distance);
    v("current_distance", m.current_distance);
    v("type", m.type);
    v("id", m.id);
    v("orientation", m.orientation);
    v("covariance", m.covariance);
    v.Extensions();
    v("horizontal_fov", m.horizontal_fov);
    v("vertical_fov", m.vertical_fov);
    v("quaternion", m.quaternion);
    v("signal_quality", m.signal_quality);
  }
};

struct Altitude {
  static constexpr MessageInfo kInfo{"ALTITUDE", 141, 47, 32};
  std::uint64_t time_usec = 0;
  float altitude_monotonic = 0, altitude_amsl = 0, altitude_local = 0, altitude_relative = 0;
  float altitude_terrain = 0, bottom_clearance = 0;  // m
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("time_usec", m.time_usec);
    v("altitude_monotonic", m.altitude_monotonic);
    v("altitude_amsl", m.altitude_amsl);
    v("altitude_local", m.altitude_local);
    v("altitude_relative", m.altitude_relative);
    v("altitude_terrain", m.altitude_terrain);
    v("bottom_clearance", m.bottom_clearance);
  }
};

struct Odometry {
  static constexpr MessageInfo kInfo{"ODOMETRY", 331, 91, 233};
  std::uint64_t time_usec = 0;
  float x = 0, y = 0, z = 0;
  std::array<float, 4> q{};
  float vx = 0, vy = 0, vz = 0;
  float rollspeed = 0, pitchspeed = 0, yawspeed = 0;
  std::array<float, 21> pose_covariance{};
  std::array<float, 21> velocity_covariance{};
  std::uint8_t frame_id = 0, child_frame_id = 0;
  std::uint8_t reset_counter = 0, estimator_type = 0;
  std::int8_t quality = 0;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("time_usec", m.time_usec);
    v("x", m.x);
    v("y", m.y);
    v("z", m.z);
    v("q", m.q);
    v("vx", m.vx);
    v("vy", m.vy);
    v("vz", m.vz);
    v("rollspeed", m.rollspeed);
    v("pitchspeed", m.pitchspeed);
    v("yawspeed", m.yawspeed);
    v("pose_covariance", m.pose_covariance);
    v("velocity_covariance", m.velocity_covariance);
    v("frame_id", m.frame_id);
    v("child_frame_id", m.child_frame_id);
    v.Extensions();
    v("reset_counter", m.reset_counter);
    v("estimator_type", m.estimator_type);
    v("quality", m.quality);
  }
};

// MAV_LANDED_STATE (common.xml): what the autopilot's own take-off and
// landing logic says; retrace's --takeoff waits for kLandedInAir.
inline constexpr std::uint8_t kLandedUndefined = 0, kLandedOnGround = 1, kLandedInAir = 2, kLandedTakeoff = 3,
                              kLandedLanding = 4;

struct ExtendedSysState {
  static constexpr MessageInfo kInfo{"EXTENDED_SYS_STATE", 245, 130, 2};
  std::uint8_t vtol_state = 0, landed_state = 0;
  template <class Self, class V>
  static void Fields(Self& m, V& v) {
    v("vtol_state", m.vtol_state);
    v("landed_state", m.landed_state);
  }
};

// Every message type above, for FindMessage and the tests.
template <class... M>
struct TypeList {};
using MessageTypes =
    TypeList<Heartbeat, SysStatus, Attitude, LocalPositionNed, GlobalPositionInt, VfrHud, CommandLong, CommandAck,
             SetPositionTargetLocalNed, DistanceSensor, Altitude, Odometry, ExtendedSysState>;

// The MessageInfo of a type in MessageTypes; nullptr for any other id.
const MessageInfo* FindMessage(std::uint32_t id);

namespace detail {

template <class T>
constexpr bool kIsArray = false;
template <class T, std::size_t N>
constexpr bool kIsArray<std::array<T, N>> = true;

// Little-endian whatever the host.
class PayloadWriter {
 public:
  explicit PayloadWriter(std::vector<std::uint8_t>* out) : out_(out) {}
  template <class T>
  void operator()(const char*, const T& value) {
    if constexpr (kIsArray<T>) {
      for (const auto& element : value) Put(element);
    } else {
      Put(value);
    }
  }
  void Extensions() {}

 private:
  template <class T>
  void Put(T value) {
    std::make_unsigned_t<std::conditional_t<std::is_floating_point_v<T>,
                                            std::conditional_t<sizeof(T) == 4, std::int32_t, std::int64_t>, T>>
        bits;
    std::memcpy(&bits, &value, sizeof value);
    for (std::size_t i = 0; i < sizeof value; ++i) out_->push_back(static_cast<std::uint8_t>(bits >> (8 * i)));
  }
  std::vector<std::uint8_t>* out_;
};

class PayloadReader {
 public:
  explicit PayloadReader(const std::vector<std::uint8_t>& in) : in_(in) {}
  template <class T>
  void operator()(const char*, T& value) {
    if constexpr (kIsArray<T>) {
      for (auto& element : value) Get(&element);
    } else {
      Get(&value);
    }
  }
  void Extensions() {}

 private:
  template <class T>
  void Get(T* value) {
    std::make_unsigned_t<std::conditional_t<std::is_floating_point_v<T>,
                                            std::conditional_t<sizeof(T) == 4, std::int32_t, std::int64_t>, T>>
        bits = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) {
      // A payload shorter than the fields (never, after the parser's zero
      // fill) reads as zeros rather than past its end.
      const std::uint8_t byte = at_ < in_.size() ? in_[at_] : 0;
      ++at_;
      bits = static_cast<decltype(bits)>(bits | (static_cast<decltype(bits)>(byte) << (8 * i)));
    }
    std::memcpy(value, &bits, sizeof(T));
  }
  const std::vector<std::uint8_t>& in_;
  std::size_t at_ = 0;
};

}  // namespace detail

template <class M>
std::vector<std::uint8_t> EncodePayload(const M& message) {
  std::vector<std::uint8_t> payload;
  payload.reserve(M::kInfo.payload_bytes);
  detail::PayloadWriter writer(&payload);
  M::Fields(message, writer);
  return payload;
}

template <class M>
std::vector<std::uint8_t> Encode(const M& message, const FrameHeader& header) {
  return EncodeFrame(M::kInfo, header, EncodePayload(message));
}

// False when `frame` carries another message.
template <class M>
bool Decode(const Frame& frame, M* message) {
  if (frame.msgid != M::kInfo.id) return false;
  *message = M{};
  detail::PayloadReader reader(frame.payload);
  M::Fields(*message, reader);
  return true;
}

}  // namespace retrace::mavlink
