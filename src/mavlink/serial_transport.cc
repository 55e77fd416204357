#include "src/mavlink/serial_transport.h"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <utility>

#include "src/mavlink/fd_wait.h"

namespace retrace::mavlink::internal {
namespace {

// The rates flight controllers' TELEM and USB ports use.
constexpr std::array<std::pair<int, speed_t>, 12> kBauds = {{{9600, B9600},
                                                             {19200, B19200},
                                                             {38400, B38400},
                                                             {57600, B57600},
                                                             {115200, B115200},
                                                             {230400, B230400},
                                                             {460800, B460800},
                                                             {500000, B500000},
                                                             {921600, B921600},
                                                             {1000000, B1000000},
                                                             {1500000, B1500000},
                                                             {2000000, B2000000}}};

// A write that does not drain within this is a stalled link, not a slow one.
constexpr int kWriteTimeoutMs = 200;

class SerialTransport final : public Transport {
 public:
  SerialTransport(int fd, std::string url) : fd_(fd), url_(std::move(url)) {}
  ~SerialTransport() override { close(fd_); }
  SerialTransport(const SerialTransport&) = delete;
  SerialTransport& operator=(const SerialTransport&) = delete;

  Status Send(const std::uint8_t* bytes, std::size_t size) override {
    std::size_t done = 0;
    while (done < size) {
      const ssize_t wrote = write(fd_, bytes + done, size - done);
      if (wrote > 0) {
        done += static_cast<std::size_t>(wrote);
        continue;
      }
      if (wrote < 0 && errno != EAGAIN && errno != EINTR) return Status::IoError(url_ + ": " + ErrnoText());
      pollfd wait{fd_, POLLOUT, 0};
      if (poll(&wait, 1, kWriteTimeoutMs) <= 0) {
        return Status::IoError(url_ + ": the device takes no more bytes (stalled for " +
                               std::to_string(kWriteTimeoutMs) + " ms)");
      }
    }
    return Status::Ok();
  }

  Status Receive(std::vector<std::uint8_t>* bytes, std::chrono::milliseconds timeout) override {
    short events = 0;
    Status status = WaitReadable(fd_, timeout, url_, &events);
    if (!status.ok() || events == 0) return status;
    if ((events & (POLLHUP | POLLERR)) != 0 && (events & POLLIN) == 0) {
      return Status::IoError(url_ + ": the device went away (unplugged?)");
    }
    std::array<std::uint8_t, 4096> buffer{};
    for (;;) {
      const ssize_t got = read(fd_, buffer.data(), buffer.size());
      if (got > 0) {
        bytes->insert(bytes->end(), buffer.begin(), buffer.begin() + got);
        continue;
      }
      if (got == 0 || errno == EAGAIN || errno == EINTR) return Status::Ok();
      return Status::IoError(url_ + ": " + ErrnoText());
    }
  }

  std::string Describe() const override { return url_; }

 private:
  int fd_;
  std::string url_;
};

}  // namespace

bool IsSupportedBaud(int baud) {
  for (const auto& [rate, code] : kBauds) {
    if (rate == baud) return true;
  }
  return false;
}

std::string SupportedBauds() {
  std::string list;
  for (const auto& [rate, code] : kBauds) list += (list.empty() ? "" : ", ") + std::to_string(rate);
  return list;
}

Status OpenSerial(const std::string& url, const TransportSpec& spec, std::unique_ptr<Transport>* transport) {
  const int fd = open(spec.device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const std::string hint = errno == EACCES ? " (is the user in the 'dialout' group?)" : "";
    return Status::IoError(url + ": cannot open " + spec.device + ": " + ErrnoText() + hint);
  }
  auto serial = std::make_unique<SerialTransport>(fd, url);
  termios settings{};
  if (tcgetattr(fd, &settings) != 0) {
    return Status::InvalidArgument(url + ": " + spec.device + " is not a serial device: " + ErrnoText());
  }
  cfmakeraw(&settings);  // 8 data bits, no parity, no echo, no line editing
  settings.c_cflag |= CLOCAL | CREAD;
  settings.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB);
  settings.c_cc[VMIN] = 0;
  settings.c_cc[VTIME] = 0;
  speed_t speed = B57600;
  for (const auto& [rate, code] : kBauds) {
    if (rate == spec.baud) speed = code;
  }
  if (cfsetispeed(&settings, speed) != 0 || cfsetospeed(&settings, speed) != 0 ||
      tcsetattr(fd, TCSANOW, &settings) != 0) {
    return Status::IoError(url + ": cannot set " + spec.device + " to " + std::to_string(spec.baud) +
                           " baud: " + ErrnoText());
  }
  tcflush(fd, TCIOFLUSH);  // bytes from before retrace opened it are stale
  *transport = std::move(serial);
  return Status::Ok();
}

}  // namespace retrace::mavlink::internal
