// The transports over the real thing: UDP on the loopback interface, and a
// serial port through a pseudo-terminal (termios on a pty behaves as on a
// USB serial adapter, baud rate aside).
#include <pty.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "retrace/mavlink/transport.h"
#include "src/testing/scripted_autopilot.h"

namespace retrace::mavlink {
namespace {

using std::chrono::milliseconds;

// Receives until `want` bytes arrived or a second passed.
std::vector<std::uint8_t> ReceiveAtLeast(Transport& transport, std::size_t want) {
  std::vector<std::uint8_t> bytes;
  for (int i = 0; i < 20 && bytes.size() < want; ++i) EXPECT_TRUE(transport.Receive(&bytes, milliseconds(50)).ok());
  return bytes;
}

TEST(TransportUrl, ParsesEveryFormAndSaysWhatIsWrong) {
  TransportSpec spec;
  ASSERT_TRUE(ParseTransportUrl("udpin://:14540", &spec).ok());
  EXPECT_EQ(spec.kind, TransportKind::kUdpIn);
  EXPECT_EQ(spec.port, 14540);
  EXPECT_EQ(spec.host, "");
  ASSERT_TRUE(ParseTransportUrl("udpout://192.168.4.1:14550", &spec).ok());
  EXPECT_EQ(spec.kind, TransportKind::kUdpOut);
  EXPECT_EQ(spec.host, "192.168.4.1");
  ASSERT_TRUE(ParseTransportUrl("serial:/dev/ttyACM0:921600", &spec).ok());
  EXPECT_EQ(spec.device, "/dev/ttyACM0");
  EXPECT_EQ(spec.baud, 921600);
  struct Bad {
    const char* url;
    const char* message;
  };
  for (const Bad& bad :
       {Bad{"", "not a MAVLink link"}, Bad{"udp://:14540", "not a MAVLink link"}, Bad{"udpin://14540", "no port"},
        Bad{"udpin://:0", "1 to 65535"}, Bad{"udpin://:70000", "1 to 65535"}, Bad{"udpin://:14540x", "1 to 65535"},
        Bad{"udpout://:14550", "no host"}, Bad{"serial:/dev/ttyACM0", "device and a baud"},
        Bad{"serial:/dev/ttyACM0:12345", "baud rate must be one of"}}) {
    const Status status = ParseTransportUrl(bad.url, &spec);
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << bad.url;
    EXPECT_NE(status.message().find(bad.message), std::string::npos) << bad.url << ": " << status.message();
  }
}

TEST(UdpTransport, ListensAnswersTheLastSenderAndRefusesABusyPort) {
  const std::string port = std::to_string(testing::FreeLoopbackUdpPort());
  std::unique_ptr<Transport> vehicle, companion;
  ASSERT_TRUE(OpenTransport("udpin://127.0.0.1:" + port, &companion).ok());
  const std::uint8_t hello[] = {0xFD, 1, 2, 3};
  EXPECT_EQ(companion->Send(hello, sizeof hello).code(), StatusCode::kFailedPrecondition)
      << "udpin has no one to answer before a peer sends";
  ASSERT_TRUE(OpenTransport("udpout://127.0.0.1:" + port, &vehicle).ok());
  ASSERT_TRUE(vehicle->Send(hello, sizeof hello).ok());
  EXPECT_EQ(ReceiveAtLeast(*companion, 4), std::vector<std::uint8_t>(hello, hello + 4));
  EXPECT_NE(companion->Describe().find("answering 127.0.0.1:"), std::string::npos) << companion->Describe();
  const std::uint8_t reply[] = {9, 8, 7};
  ASSERT_TRUE(companion->Send(reply, sizeof reply).ok());
  EXPECT_EQ(ReceiveAtLeast(*vehicle, 3), std::vector<std::uint8_t>(reply, reply + 3));
  std::vector<std::uint8_t> none;
  EXPECT_TRUE(vehicle->Receive(&none, milliseconds(10)).ok());
  EXPECT_TRUE(none.empty()) << "a timeout is not an error";

  std::unique_ptr<Transport> second;
  const Status busy = OpenTransport("udpin://127.0.0.1:" + port, &second);
  EXPECT_EQ(busy.code(), StatusCode::kIoError);
  EXPECT_NE(busy.message().find("in use"), std::string::npos) << busy.message();
}

TEST(SerialTransport, ReadsAndWritesAPseudoTerminal) {
  int master = -1, slave = -1;
  char name[256] = {};
  ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
  std::unique_ptr<Transport> serial;
  const Status opened = OpenTransport(std::string("serial:") + name + ":921600", &serial);
  ASSERT_TRUE(opened.ok()) << opened.ToString();
  const std::uint8_t down[] = {0xFD, 0x09, 0x00, 0x0A};  // a 0x0A must not become CR LF: raw mode
  ASSERT_EQ(write(master, down, sizeof down), static_cast<ssize_t>(sizeof down));
  EXPECT_EQ(ReceiveAtLeast(*serial, 4), std::vector<std::uint8_t>(down, down + 4));
  const std::uint8_t up[] = {0x0D, 0x0A, 0x11, 0x13};  // nor CR, nor XON/XOFF eaten
  ASSERT_TRUE(serial->Send(up, sizeof up).ok());
  std::uint8_t got[4] = {};
  std::size_t have = 0;
  for (int i = 0; i < 20 && have < 4; ++i) {
    const ssize_t n = read(master, got + have, 4 - have);
    if (n > 0) have += static_cast<std::size_t>(n);
  }
  EXPECT_EQ(std::vector<std::uint8_t>(got, got + have), std::vector<std::uint8_t>(up, up + 4));
  serial.reset();
  close(slave);
  close(master);
}

TEST(SerialTransport, AMissingOrWrongDeviceIsNamed) {
  std::unique_ptr<Transport> serial;
  Status status = OpenTransport("serial:/dev/retrace-no-such-tty:57600", &serial);
  EXPECT_EQ(status.code(), StatusCode::kIoError);
  EXPECT_NE(status.message().find("No such file"), std::string::npos) << status.message();
  status = OpenTransport("serial:/dev/null:57600", &serial);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("not a serial device"), std::string::npos) << status.message();
  EXPECT_EQ(serial, nullptr);
}

}  // namespace
}  // namespace retrace::mavlink
