#pragma once
// Fair share between owners: the next job is the first queued job of the owner with the
// fewest running jobs; ties go to the owner served longest ago, then to the older job.
// One member's 200-job sweep therefore takes turns with another member's single job.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "server/store.h"

namespace pileflow::server {

class FairShareScheduler {
 public:
  std::optional<std::int64_t> pick(const std::vector<OwnerQueue>& owners) const;
  void served(const std::string& owner) { last_served_[owner] = ++clock_; }

 private:
  std::map<std::string, std::uint64_t> last_served_;  // 0 (absent): never served
  std::uint64_t clock_ = 0;
};

}  // namespace pileflow::server
