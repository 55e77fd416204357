#include "retrace/mavlink/command_protocol.h"

#include <cmath>

namespace retrace::mavlink {

const char* CommandOutcomeName(CommandOutcome outcome) {
  switch (outcome) {
    case CommandOutcome::kNotSent: return "not sent";
    case CommandOutcome::kWaiting: return "waiting for its answer";
    case CommandOutcome::kInProgress: return "in progress";
    case CommandOutcome::kAccepted: return "accepted";
    case CommandOutcome::kTemporarilyRejected: return "temporarily rejected";
    case CommandOutcome::kRefused: return "refused";
    case CommandOutcome::kNoAnswer: return "no answer";
  }
  return "?";
}

std::string MavResultName(std::uint8_t result) {
  static const char* kNames[] = {"ACCEPTED",         "TEMPORARILY_REJECTED", "DENIED",    "UNSUPPORTED",
                                 "FAILED",           "IN_PROGRESS",          "CANCELLED", "COMMAND_LONG_ONLY",
                                 "COMMAND_INT_ONLY", "UNSUPPORTED_MAV_FRAME"};
  if (result < sizeof kNames / sizeof kNames[0]) return kNames[result];
  return "result " + std::to_string(result);
}

std::string MavCommandName(std::uint16_t command) {
  switch (command) {
    case kCmdNavTakeoff: return "NAV_TAKEOFF";
    case kCmdDoSetMode: return "DO_SET_MODE";
    case kCmdComponentArmDisarm: return "COMPONENT_ARM_DISARM";
    default: return "command " + std::to_string(command);
  }
}

Status CommandProtocolOptions::Check() const {
  if (!(std::isfinite(ack_timeout_s) && ack_timeout_s >= 0.05 && ack_timeout_s <= 30)) {
    return Status::InvalidArgument("command protocol: ack_timeout_s must be in [0.05, 30] s");
  }
  // The confirmation field is a uint8: 255 re-sends at most.
  if (!(max_transmissions >= 1 && max_transmissions <= 256)) {
    return Status::InvalidArgument("command protocol: max_transmissions must be in [1, 256]");
  }
  return Status::Ok();
}

std::string CommandState::Describe(std::uint16_t command) const {
  std::string text = MavCommandName(command) + ": ";
  switch (outcome) {
    case CommandOutcome::kTemporarilyRejected:
    case CommandOutcome::kRefused:
    case CommandOutcome::kAccepted:
    case CommandOutcome::kInProgress: return text + MavResultName(result);
    case CommandOutcome::kNoAnswer:
      return text + "no answer to " + std::to_string(transmissions) + " transmission" + (transmissions == 1 ? "" : "s");
    case CommandOutcome::kNotSent:
    case CommandOutcome::kWaiting: break;
  }
  return text + CommandOutcomeName(outcome);
}

CommandLong CommandProtocol::Start(CommandLong command, double now_s) {
  command.confirmation = 0;
  Request& request = requests_[command.command];
  request.message = command;
  request.state = {CommandOutcome::kWaiting, 0, 1, now_s};
  return command;
}

bool CommandProtocol::OnAck(const CommandAck& ack, double now_s) {
  auto found = requests_.find(ack.command);
  if (found == requests_.end()) return false;
  CommandState& state = found->second.state;
  state.result = ack.result;
  state.changed_s = now_s;
  switch (ack.result) {
    case kMavResultAccepted: state.outcome = CommandOutcome::kAccepted; break;
    case kMavResultInProgress: state.outcome = CommandOutcome::kInProgress; break;
    case kMavResultTemporarilyRejected: state.outcome = CommandOutcome::kTemporarilyRejected; break;
    default: state.outcome = CommandOutcome::kRefused; break;
  }
  return true;
}

std::vector<CommandLong> CommandProtocol::Resends(double now_s) {
  std::vector<CommandLong> due;
  for (auto& [id, request] : requests_) {
    CommandState& state = request.state;
    // In progress, the autopilot has it: the protocol asks the sender to
    // wait longer, and a re-send could restart a long command.
    if (state.outcome != CommandOutcome::kWaiting || now_s - state.changed_s < options_.ack_timeout_s) continue;
    if (state.transmissions >= options_.max_transmissions) {
      state.outcome = CommandOutcome::kNoAnswer;
      state.changed_s = now_s;
      continue;
    }
    request.message.confirmation = static_cast<std::uint8_t>(state.transmissions);
    ++state.transmissions;
    state.changed_s = now_s;
    due.push_back(request.message);
  }
  return due;
}

CommandState CommandProtocol::State(std::uint16_t command) const {
  auto found = requests_.find(command);
  return found == requests_.end() ? CommandState{} : found->second.state;
}

}  // namespace retrace::mavlink
