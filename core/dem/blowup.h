#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>

namespace pileflow::dem {

// A numerical blow-up: names the step, the time, the grain and the quantity.
class BlowUp : public std::runtime_error {
 public:
  BlowUp(std::uint64_t step, double time, std::uint64_t grain_id, const std::string& quantity)
      : std::runtime_error("simulation blew up at step " + std::to_string(step) + ", t = " +
                           std::to_string(time) + " (core units), grain " +
                           std::to_string(grain_id) + ": " + quantity),
        step_(step), grain_id_(grain_id) {}
  std::uint64_t step() const { return step_; }
  std::uint64_t grain_id() const { return grain_id_; }

 private:
  std::uint64_t step_;
  std::uint64_t grain_id_;
};

}  // namespace pileflow::dem
