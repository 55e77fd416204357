#include <charconv>

#include "retrace/mavlink/transport.h"
#include "src/mavlink/serial_transport.h"
#include "src/mavlink/udp_transport.h"

namespace retrace::mavlink {
namespace {

constexpr const char* kForms =
    "; use udpin://:PORT, udpin://ADDRESS:PORT, udpout://HOST:PORT or serial:DEVICE:BAUD "
    "(e.g. udpin://:14540, udpout://127.0.0.1:14580, serial:/dev/ttyACM0:921600)";

bool ParseInt(const std::string& text, int* value) {
  const char* end = text.data() + text.size();
  auto [at, error] = std::from_chars(text.data(), end, *value);
  return error == std::errc() && at == end && !text.empty();
}

Status ParseHostPort(const std::string& url, const std::string& rest, bool host_required, TransportSpec* spec) {
  const auto colon = rest.rfind(':');
  if (colon == std::string::npos) return Status::InvalidArgument("'" + url + "' has no port" + kForms);
  spec->host = rest.substr(0, colon);
  if (host_required && spec->host.empty()) return Status::InvalidArgument("'" + url + "' has no host" + kForms);
  if (!ParseInt(rest.substr(colon + 1), &spec->port) || spec->port < 1 || spec->port > 65535) {
    return Status::InvalidArgument("'" + url + "': the port must be a number from 1 to 65535");
  }
  return Status::Ok();
}

}  // namespace

Status ParseTransportUrl(const std::string& url, TransportSpec* spec) {
  *spec = TransportSpec{};
  const auto starts = [&](const char* prefix) { return url.rfind(prefix, 0) == 0; };
  if (starts("udpin://")) {
    spec->kind = TransportKind::kUdpIn;
    return ParseHostPort(url, url.substr(8), false, spec);
  }
  if (starts("udpout://")) {
    spec->kind = TransportKind::kUdpOut;
    return ParseHostPort(url, url.substr(9), true, spec);
  }
  if (starts("serial:")) {
    spec->kind = TransportKind::kSerial;
    const std::string rest = url.substr(7);
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0) {
      return Status::InvalidArgument("'" + url + "' needs a device and a baud rate" + kForms);
    }
    spec->device = rest.substr(0, colon);
    if (!ParseInt(rest.substr(colon + 1), &spec->baud) || !internal::IsSupportedBaud(spec->baud)) {
      return Status::InvalidArgument("'" + url + "': the baud rate must be one of " + internal::SupportedBauds());
    }
    return Status::Ok();
  }
  return Status::InvalidArgument("'" + url + "' is not a MAVLink link" + kForms);
}

Status OpenTransport(const std::string& url, std::unique_ptr<Transport>* transport) {
  transport->reset();
  TransportSpec spec;
  Status status = ParseTransportUrl(url, &spec);
  if (!status.ok()) return status;
  if (spec.kind == TransportKind::kSerial) return internal::OpenSerial(url, spec, transport);
  return internal::OpenUdp(url, spec, transport);
}

}  // namespace retrace::mavlink
