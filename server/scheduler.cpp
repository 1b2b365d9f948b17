#include "server/scheduler.h"

#include <tuple>

namespace pileflow::server {

std::optional<std::int64_t> FairShareScheduler::pick(const std::vector<OwnerQueue>& owners) const {
  const OwnerQueue* best = nullptr;
  auto rank = [this](const OwnerQueue& owner) {
    const auto served = last_served_.find(owner.owner);
    return std::tuple(owner.running, served == last_served_.end() ? 0 : served->second, owner.first_queued_id);
  };
  for (const auto& owner : owners) {
    if (best == nullptr || rank(owner) < rank(*best)) best = &owner;
  }
  if (best == nullptr) return std::nullopt;
  return best->first_queued_id;
}

}  // namespace pileflow::server
