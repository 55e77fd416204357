#pragma once

// The byte links a MAVLink vehicle speaks over: UDP (as PX4 SITL, MAVProxy
// and most companion set-ups use) and a serial port (a flight controller's
// TELEM port or USB). One small interface, so the vehicle link does not care
// which.

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "retrace/core/status.h"

namespace retrace::mavlink {

enum class TransportKind { kUdpIn, kUdpOut, kSerial };

// A parsed transport URL:
//   udpin://:PORT or udpin://ADDRESS:PORT  listen on PORT, answer whoever sent last
//                                          (as MAVSDK's udp://:PORT does)
//   udpout://HOST:PORT                      send there, read its replies
//   serial:/dev/ttyACM0:921600              a serial device at a baud rate
struct TransportSpec {
  TransportKind kind = TransportKind::kUdpIn;
  std::string host;    // udp: an IPv4 address or name ("" = any, for udpin)
  int port = 0;        // udp: 1-65535
  std::string device;  // serial
  int baud = 0;        // serial: one termios knows (9600 ... 4000000)
};

// InvalidArgument naming what is wrong with `url` (the scheme, the port, the
// baud rate), with the accepted forms.
Status ParseTransportUrl(const std::string& url, TransportSpec* spec);

// Not thread-safe: the vehicle link sends and receives from one thread.
class Transport {
 public:
  virtual ~Transport() = default;
  // Sends the bytes (one datagram over UDP). FailedPrecondition for a
  // udpin link no peer has sent to yet; IoError when the system refuses.
  virtual Status Send(const std::uint8_t* bytes, std::size_t size) = 0;
  // Waits up to `timeout` for bytes and appends them (none on a timeout,
  // which is not an error).
  virtual Status Receive(std::vector<std::uint8_t>* bytes, std::chrono::milliseconds timeout) = 0;
  // The URL it was opened with, and for udpin the peer it answers.
  virtual std::string Describe() const = 0;
};

// Opens the link `url` names; the Status says why it could not (no such
// device, port in use, a host that does not resolve).
Status OpenTransport(const std::string& url, std::unique_ptr<Transport>* transport);

}  // namespace retrace::mavlink
