#pragma once
// Sweeps: a grid of JobSpecs with replicate seeds, from `pileflow sweep --set key=a,b,c`
// or from a sweep file (docs/service.md, "Sweep files"). A sweep file is JSON:
//
//   {"about": "...", "preset": "paper-2d", "set": {"duration_s": 5},
//    "grids": [{"grid": {"restitution": [0.7, 0.8, 0.9], "amplitude_mm": "0.024,0.04,0.064"},
//               "replicates": 5},
//              {"grid": {"disk_radius_mm": [80]}, "replicates": 3}]}
//
// Each block of "grids" is a Cartesian product over its keys (in the file's order,
// replicates innermost: seed, seed+1, ...); the sweep is the blocks one after another.
// A grid value is a list of numbers or strings, or one string "a,b,c" or "lo:hi:step".
// Every key the file names is checked: an unknown one is refused, naming it.
#include <string>
#include <utility>
#include <vector>

#include "pileflow.pb.h"

namespace pileflow::job {

// The values of one grid axis: "a,b,c" or "lo:hi:step" (hi included within 1e-9 of a
// step). Throws SpecError naming key for an empty list or a malformed range.
std::vector<std::string> grid_values(const std::string& key, const std::string& text);

// One block: axes (field name, values) crossed in order, each point run `replicates` times.
struct SweepBlock {
  std::vector<std::pair<std::string, std::vector<std::string>>> axes;
  int replicates = 1;
};

// The Cartesian product of each block's axes on top of base, blocks concatenated; every
// spec validated. Throws SpecError (or std::invalid_argument) for the first bad value.
std::vector<proto::JobSpec> expand_sweep(const proto::JobSpec& base, const std::vector<SweepBlock>& blocks);

// A sweep file's contents: the base spec (its preset with "set" applied on top) and blocks.
struct SweepFile {
  std::string about;
  proto::JobSpec base;
  std::vector<SweepBlock> blocks;
};

// Parses a sweep file's text. source names the file in messages. Throws
// std::invalid_argument naming the key and what is allowed.
SweepFile parse_sweep_file(const std::string& text, const std::string& source);

}  // namespace pileflow::job
