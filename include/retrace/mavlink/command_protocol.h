#pragma once

// The companion's side of MAVLink's command protocol (mavlink.io, "Command
// Protocol"): a COMMAND_LONG waits for the COMMAND_ACK of its command id,
// and is sent again, its confirmation counted up, when none comes in time.
// What the answer means for the flight (ask again after a temporary
// refusal, give up after a denial) is the caller's: the protocol only says
// where each command stands. Pure: the clock passed in, no I/O.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/mavlink/messages.h"

namespace retrace::mavlink {

enum class CommandOutcome {
  kNotSent,
  kWaiting,     // sent, no answer yet
  kInProgress,  // MAV_RESULT_IN_PROGRESS: the autopilot is still at it
  kAccepted,
  // MAV_RESULT_TEMPORARILY_REJECTED: it may be accepted if asked again
  // later (PX4 refuses OFFBOARD so until it has seen set-points stream).
  kTemporarilyRejected,
  kRefused,   // any other result (denied, unsupported, failed, ...): asking again will not help
  kNoAnswer,  // no answer to any of the transmissions
};
const char* CommandOutcomeName(CommandOutcome outcome);
// "ACCEPTED", "TEMPORARILY_REJECTED", ... (common.xml's MAV_RESULT), or "result N".
std::string MavResultName(std::uint8_t result);

struct CommandProtocolOptions {
  // How long a transmission waits for its answer. mavlink.io leaves it to
  // the sender; 1 s is many round trips even over a telemetry radio, and
  // three tries fit well inside the time a pilot would wait.
  double ack_timeout_s = 1.0;
  int max_transmissions = 3;  // the first and two confirmations
  Status Check() const;
};

struct CommandState {
  CommandOutcome outcome = CommandOutcome::kNotSent;
  std::uint8_t result = 0;  // the MAV_RESULT, once answered
  int transmissions = 0;
  double changed_s = -1;  // when last sent or answered
  // "DO_SET_MODE: TEMPORARILY_REJECTED", "ARM: no answer to 3 transmissions" ...
  std::string Describe(std::uint16_t command) const;
};

// One request in flight per command id: asking again replaces it, as an
// autopilot also takes a repeated command for the newest.
class CommandProtocol {
 public:
  explicit CommandProtocol(const CommandProtocolOptions& options = {}) : options_(options) {}
  // A new request: returns it as it must go out (confirmation 0).
  CommandLong Start(CommandLong command, double now_s);
  // An answer heard from the vehicle. False when it answers no command
  // sent (a stray or forged ack changes nothing).
  bool OnAck(const CommandAck& ack, double now_s);
  // The transmissions due now (confirmation counted up); a request out of
  // tries becomes kNoAnswer. An ack arriving after that still counts.
  std::vector<CommandLong> Resends(double now_s);
  CommandState State(std::uint16_t command) const;

 private:
  struct Request {
    CommandLong message;
    CommandState state;
  };
  CommandProtocolOptions options_;
  std::map<std::uint16_t, Request> requests_;  // a handful of command ids
};

// MAV_CMD names for messages: "DO_SET_MODE", "COMPONENT_ARM_DISARM",
// "NAV_TAKEOFF", else "command N".
std::string MavCommandName(std::uint16_t command);

}  // namespace retrace::mavlink
