#pragma once

#include <cstdint>

namespace retrace::mavlink {

// The autopilots' own custom_mode numbers, which MAVLink leaves to each
// firmware. The link asks for them and reads them back; the simulated
// autopilot (sim_vehicle) reports them.

// PX4 (src/modules/commander/px4_custom_mode.h): main mode in bits 16-23,
// AUTO's sub-mode in bits 24-31.
inline constexpr std::uint32_t kPx4MainPosition = 3;
inline constexpr std::uint32_t kPx4MainAuto = 4;
inline constexpr std::uint32_t kPx4MainOffboard = 6;
inline constexpr std::uint32_t kPx4AutoSubTakeoff = 2;
inline constexpr std::uint32_t kPx4AutoSubLoiter = 3;
inline constexpr std::uint32_t Px4MainMode(std::uint32_t custom_mode) { return (custom_mode >> 16) & 0xFF; }
inline constexpr std::uint32_t Px4SubMode(std::uint32_t custom_mode) { return (custom_mode >> 24) & 0xFF; }

// ArduCopter's Mode::Number (ArduCopter/mode.h): the whole custom_mode.
inline constexpr std::uint32_t kCopterGuided = 4;
inline constexpr std::uint32_t kCopterLoiter = 5;

}  // namespace retrace::mavlink
