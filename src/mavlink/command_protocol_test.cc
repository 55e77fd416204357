// The command protocol's bookkeeping (mavlink.io, "Command Protocol"):
// answers matched by command id, re-sends counted in the confirmation
// field, silence and refusals told apart.

#include "retrace/mavlink/command_protocol.h"

#include <cmath>

#include <gtest/gtest.h>

namespace retrace::mavlink {
namespace {

CommandLong Command(std::uint16_t id) {
  CommandLong command;
  command.command = id;
  command.param2 = 6;
  command.confirmation = 7;  // a caller's stale value: a new request starts at 0
  return command;
}

CommandAck Ack(std::uint16_t id, std::uint8_t result) {
  CommandAck ack;
  ack.command = id;
  ack.result = result;
  return ack;
}

TEST(CommandProtocol, ResendsWithTheConfirmationCountedUpThenGivesUp) {
  CommandProtocol protocol({1.0, 3});
  EXPECT_EQ(protocol.State(kCmdDoSetMode).outcome, CommandOutcome::kNotSent);
  EXPECT_EQ(protocol.Start(Command(kCmdDoSetMode), 10.0).confirmation, 0);
  EXPECT_EQ(protocol.State(kCmdDoSetMode).outcome, CommandOutcome::kWaiting);
  EXPECT_TRUE(protocol.Resends(10.9).empty()) << "re-sent before its answer was due";
  std::vector<CommandLong> due = protocol.Resends(11.0);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].confirmation, 1);
  EXPECT_EQ(due[0].param2, 6) << "a re-send carries the request's parameters";
  due = protocol.Resends(12.0);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].confirmation, 2);
  EXPECT_TRUE(protocol.Resends(13.0).empty()) << "more than max_transmissions";
  const CommandState state = protocol.State(kCmdDoSetMode);
  EXPECT_EQ(state.outcome, CommandOutcome::kNoAnswer);
  EXPECT_EQ(state.transmissions, 3);
  EXPECT_EQ(state.Describe(kCmdDoSetMode), "DO_SET_MODE: no answer to 3 transmissions");
  // A late answer still counts: the vehicle did get it.
  EXPECT_TRUE(protocol.OnAck(Ack(kCmdDoSetMode, kMavResultAccepted), 13.5));
  EXPECT_EQ(protocol.State(kCmdDoSetMode).outcome, CommandOutcome::kAccepted);
}

TEST(CommandProtocol, TellsTheAnswersApartAndIgnoresAcksForNothingSent) {
  CommandProtocol protocol;
  EXPECT_FALSE(protocol.OnAck(Ack(kCmdNavTakeoff, kMavResultAccepted), 0.0)) << "an ack for no request";
  EXPECT_EQ(protocol.State(kCmdNavTakeoff).outcome, CommandOutcome::kNotSent);
  protocol.Start(Command(kCmdDoSetMode), 0.0);
  protocol.Start(Command(kCmdComponentArmDisarm), 0.0);
  protocol.Start(Command(kCmdNavTakeoff), 0.0);
  EXPECT_TRUE(protocol.OnAck(Ack(kCmdDoSetMode, kMavResultTemporarilyRejected), 0.2));
  EXPECT_TRUE(protocol.OnAck(Ack(kCmdComponentArmDisarm, kMavResultDenied), 0.2));
  EXPECT_TRUE(protocol.OnAck(Ack(kCmdNavTakeoff, kMavResultInProgress), 0.2));
  EXPECT_EQ(protocol.State(kCmdDoSetMode).outcome, CommandOutcome::kTemporarilyRejected);
  EXPECT_EQ(protocol.State(kCmdDoSetMode).changed_s, 0.2);
  EXPECT_EQ(protocol.State(kCmdComponentArmDisarm).outcome, CommandOutcome::kRefused);
  EXPECT_EQ(protocol.State(kCmdComponentArmDisarm).Describe(kCmdComponentArmDisarm), "COMPONENT_ARM_DISARM: DENIED");
  EXPECT_EQ(protocol.State(kCmdNavTakeoff).outcome, CommandOutcome::kInProgress);
  // Answered, none is re-sent; in progress included (a re-send could
  // restart a long command).
  EXPECT_TRUE(protocol.Resends(60.0).empty());
  EXPECT_TRUE(protocol.OnAck(Ack(kCmdNavTakeoff, kMavResultAccepted), 61.0));
  EXPECT_EQ(protocol.State(kCmdNavTakeoff).outcome, CommandOutcome::kAccepted);
  // Asking again replaces the answer with a new wait.
  protocol.Start(Command(kCmdDoSetMode), 62.0);
  EXPECT_EQ(protocol.State(kCmdDoSetMode).outcome, CommandOutcome::kWaiting);
  EXPECT_EQ(protocol.State(kCmdDoSetMode).transmissions, 1);
  EXPECT_EQ(MavResultName(200), "result 200");
}

TEST(CommandProtocol, ChecksItsOptions) {
  EXPECT_TRUE(CommandProtocolOptions{}.Check().ok());
  EXPECT_FALSE((CommandProtocolOptions{0.0, 3}.Check().ok()));
  EXPECT_FALSE((CommandProtocolOptions{NAN, 3}.Check().ok()));
  EXPECT_FALSE((CommandProtocolOptions{1.0, 0}.Check().ok()));
  EXPECT_FALSE((CommandProtocolOptions{1.0, 300}.Check().ok()));
}

}  // namespace
}  // namespace retrace::mavlink
