#pragma once
// The settled pile of a DEM job as a LAMMPS data file and input script (core/interop/
// lammps_input.h) that run the rest of the job: the ramp and the vibrated duration, with a
// dump of the free grains at the job's profile cadence that `pileflow analyze --format
// lammps-dump` reads (the command line is in the script's header).
#include <map>
#include <string>

#include "core/dem/world.h"
#include "pileflow.pb.h"

namespace pileflow::job {

inline constexpr const char* kLammpsData = "pile.data";
inline constexpr const char* kLammpsInput = "in.pile";
inline constexpr const char* kLammpsDump = "dump.pile.gz";

// Why a job cannot be exported to LAMMPS, or empty where it can: a DEM job with the
// linear contact law on the whole disk (LAMMPS has no counterpart of the Hertz-Mindlin
// law's damping, nor periodicity in an angle). The daemon and `pileflow run
// --export-lammps` both ask this before the job runs.
std::string lammps_export_refusal(const proto::JobSpec& spec);

// `settled` is the world handed to Hooks::settled. Files by name: pile.data, in.pile.
std::map<std::string, std::string> lammps_export(const proto::JobSpec& spec, const dem::World& settled);

// The `pileflow analyze` command line for the dump that in.pile writes.
std::string lammps_analyze_command(const proto::JobSpec& spec, const dem::World& settled);

}  // namespace pileflow::job
