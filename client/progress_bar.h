#pragma once
// A one-line progress bar with ETA on stderr, for terminals.
#include <chrono>
#include <cstdio>
#include <string>

namespace pileflow::client {

class ProgressBar {
 public:
  void update(double fraction, const std::string& stage, double sim_time_s) {
    using namespace std::chrono;
    const double elapsed = duration<double>(steady_clock::now() - start_).count();
    const double eta = fraction > 1e-3 ? elapsed * (1.0 - fraction) / fraction : 0.0;
    const int width = 30;
    const int filled = static_cast<int>(fraction * width + 0.5);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r[%s] %5.1f%% %-8s t=%7.3f s  elapsed %5.0f s  ETA %5.0f s ", bar.c_str(),
                 100.0 * fraction, stage.c_str(), sim_time_s, elapsed, eta);
    std::fflush(stderr);
  }
  void finish() { std::fprintf(stderr, "\n"); }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace pileflow::client
