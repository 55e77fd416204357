#pragma once

#include <memory>
#include <string>

#include "retrace/mavlink/transport.h"

namespace retrace::mavlink::internal {

// IPv4 UDP: udpin binds and answers the last sender, udpout sends to a
// fixed peer from an ephemeral port and reads whatever comes back to it.
Status OpenUdp(const std::string& url, const TransportSpec& spec, std::unique_ptr<Transport>* transport);

}  // namespace retrace::mavlink::internal
