#pragma once
// The laboratory profile file, `# pileflow-profiles v1` (docs/lab-format.md).
#include <istream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/analysis/frame.h"

namespace pileflow::analysis {

struct LabHeader {
  Geometry geometry = Geometry::axisymmetric;
  double pixel_pitch_mm = 0.0;
  double first_pixel_r_mm = 0.0;  // optional key; pixel i is at first + i * pitch
  double frame_rate_hz = 0.0;
  double amplitude_mm = 0.0;
  double frequency_hz = 0.0;
  double grain_diameter_mm = 0.0;
  double repose_slope = 0.0;
  double disk_radius_mm = 0.0;
  // Optional: the analysis parameters of the job that wrote a simulated file, so that
  // `pileflow analyze --job-parameters` can repeat the job's own analysis.
  std::vector<double> analysis_r_mm{};  // empty: not in the file
  double flux_window_s = 0.0;         // 0: not in the file
  double slope_half_window_mm = 0.0;  // 0: not in the file
  // Optional: a wall on the axis of this radius (a periodic sector's post, mm; 0: none).
  // Empty pixels inside it hold no material (ProfileGrid::wall_radius_mm).
  double wall_radius_mm = 0.0;
};

struct LabProfiles {
  LabHeader header;
  ProfileSeries series;  // NaN for empty cells (sensor dropouts)
};

// A file that does not follow the format. what() reads "<source>:<line>: <problem>".
class LabFormatError : public std::runtime_error {
 public:
  LabFormatError(const std::string& source, std::size_t line, const std::string& problem);
  std::size_t line() const { return line_; }

 private:
  std::size_t line_;
};

// Reads the whole stream; `source` names it in error messages (the file name).
LabProfiles read_lab_profiles(std::istream& in, const std::string& source);

// Writes the same format (round-trips through read_lab_profiles); NaN becomes an empty cell.
std::string write_lab_profiles(const LabProfiles& profiles);

}  // namespace pileflow::analysis
