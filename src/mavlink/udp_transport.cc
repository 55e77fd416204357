#include "src/mavlink/udp_transport.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>

#include "src/mavlink/fd_wait.h"

namespace retrace::mavlink::internal {
namespace {

std::string AddressText(const sockaddr_in& address) {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &address.sin_addr, text, sizeof text);
  return std::string(text) + ":" + std::to_string(ntohs(address.sin_port));
}

Status Resolve(const std::string& host, int port, sockaddr_in* address) {
  *address = sockaddr_in{};
  address->sin_family = AF_INET;
  address->sin_port = htons(static_cast<std::uint16_t>(port));
  if (host.empty()) {
    address->sin_addr.s_addr = htonl(INADDR_ANY);
    return Status::Ok();
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (rc != 0 || found == nullptr) {
    return Status::InvalidArgument("cannot resolve '" + host + "' to an IPv4 address: " + gai_strerror(rc));
  }
  address->sin_addr = reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr;
  freeaddrinfo(found);
  return Status::Ok();
}

class UdpTransport final : public Transport {
 public:
  UdpTransport(int fd, std::string url, bool listening) : fd_(fd), url_(std::move(url)), listening_(listening) {}
  ~UdpTransport() override { close(fd_); }
  UdpTransport(const UdpTransport&) = delete;
  UdpTransport& operator=(const UdpTransport&) = delete;

  void SetPeer(const sockaddr_in& peer) {
    peer_ = peer;
    has_peer_ = true;
  }

  Status Send(const std::uint8_t* bytes, std::size_t size) override {
    if (!has_peer_) {
      return Status::FailedPrecondition(url_ + ": no peer has sent anything yet, so there is no one to answer");
    }
    const ssize_t sent =
        sendto(fd_, bytes, size, MSG_NOSIGNAL, reinterpret_cast<const sockaddr*>(&peer_), sizeof peer_);
    if (sent < 0) return Status::IoError(url_ + ": cannot send to " + AddressText(peer_) + ": " + ErrnoText());
    return Status::Ok();
  }

  Status Receive(std::vector<std::uint8_t>* bytes, std::chrono::milliseconds timeout) override {
    short events = 0;
    Status status = WaitReadable(fd_, timeout, url_, &events);
    if (!status.ok() || events == 0) return status;
    // Every datagram waiting, so a burst is not read one per call.
    for (;;) {
      sockaddr_in from{};
      socklen_t from_size = sizeof from;
      const ssize_t got =
          recvfrom(fd_, buffer_.data(), buffer_.size(), MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &from_size);
      if (got < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return Status::Ok();
        // A udpout peer that is not listening (yet) answers with ICMP
        // port-unreachable, reported here: not a broken link.
        if (errno == ECONNREFUSED) return Status::Ok();
        return Status::IoError(url_ + ": " + ErrnoText());
      }
      if (listening_) SetPeer(from);
      bytes->insert(bytes->end(), buffer_.begin(), buffer_.begin() + got);
    }
  }

  std::string Describe() const override {
    if (!listening_) return url_;
    return url_ + (has_peer_ ? " (answering " + AddressText(peer_) + ")" : " (no peer yet)");
  }

 private:
  int fd_;
  std::string url_;
  bool listening_;
  sockaddr_in peer_{};
  bool has_peer_ = false;
  std::array<std::uint8_t, 65536> buffer_{};
};

}  // namespace

Status OpenUdp(const std::string& url, const TransportSpec& spec, std::unique_ptr<Transport>* transport) {
  sockaddr_in address{};
  Status status = Resolve(spec.host, spec.port, &address);
  if (!status.ok()) return status.WithContext(url);
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Status::IoError(url + ": cannot make a UDP socket: " + ErrnoText());
  const bool listening = spec.kind == TransportKind::kUdpIn;
  auto udp = std::make_unique<UdpTransport>(fd, url, listening);
  if (listening) {
    if (bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
      const std::string why = errno == EADDRINUSE ? "the port is in use (another retrace, or MAVProxy?)" : ErrnoText();
      return Status::IoError(url + ": cannot listen on " + AddressText(address) + ": " + why);
    }
  } else {
    udp->SetPeer(address);
  }
  *transport = std::move(udp);
  return Status::Ok();
}

}  // namespace retrace::mavlink::internal
