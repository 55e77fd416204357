#include "retrace/mavlink/messages.h"

namespace retrace::mavlink {
namespace {

template <class... M>
const MessageInfo* Find(std::uint32_t id, TypeList<M...>) {
  const MessageInfo* found = nullptr;
  (void)((M::kInfo.id == id && (found = &M::kInfo) != nullptr) || ...);
  return found;
}

}  // namespace

const MessageInfo* FindMessage(std::uint32_t id) { return Find(id, MessageTypes{}); }

}  // namespace retrace::mavlink
