#pragma once

#include <memory>
#include <string>

#include "retrace/mavlink/transport.h"

namespace retrace::mavlink::internal {

bool IsSupportedBaud(int baud);
std::string SupportedBauds();  // for messages

// A serial device through termios: raw 8N1, no flow control.
Status OpenSerial(const std::string& url, const TransportSpec& spec, std::unique_ptr<Transport>* transport);

}  // namespace retrace::mavlink::internal
