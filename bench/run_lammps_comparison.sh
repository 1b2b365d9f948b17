#!/usr/bin/env bash
# Builds the benchmarks in build-bench/ and runs the pileflow-vs-LAMMPS comparison and the
# memory-per-grain measurement (bench/RESULTS.md, "DEM throughput vs LAMMPS"). LAMMPS
# inputs are generated into a temporary directory, never into the source tree.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build-bench -j1 --target bench_dem_vs_lammps bench_memory test_dem
work="$(mktemp -d /tmp/pileflow-lammps.XXXXXX)"
echo "# machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; lmp: $(command -v lmp)"
build-bench/bench_dem_vs_lammps --scene both --steps 20000 --steps-3d 5000 --warmup 2000 --workdir "$work" "$@"
build-bench/bench_memory --steps 300
