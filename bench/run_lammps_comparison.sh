#!/usr/bin/env bash
# Builds the benchmarks in build-bench/ and runs the pileflow-vs-LAMMPS comparison (LAMMPS
# at four skins, gran/hooke/history and granular; 1 and 2 threads) and the paper-3d-scale
# memory and stepping measurement (bench/RESULTS.md, "DEM throughput vs LAMMPS"). LAMMPS
# inputs are generated into a temporary directory, never into the source tree. Needs the
# Debian package lammps (`apt-get install lammps`).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v lmp >/dev/null || { echo "run_lammps_comparison: lmp not found (apt-get install lammps)" >&2; exit 2; }
cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build-bench -j2 --target bench_dem_vs_lammps bench_memory
work="$(mktemp -d /tmp/pileflow-lammps.XXXXXX)"
echo "# machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; lmp: $(command -v lmp)"
build-bench/bench_dem_vs_lammps --scene both --steps 20000 --steps-3d 3000 --warmup 2000 --threads 1,2 \
  --lammps-skins 0.1,0.2,0.3,0.46 --lammps-styles hooke/history,granular --workdir "$work" "$@"
OMP_WAIT_POLICY=PASSIVE build-bench/bench_dem_vs_lammps --scene both --steps 20000 --steps-3d 3000 --warmup 2000 \
  --threads 1 --lammps-skins 0.2,0.3,0.46 --lammps-styles hooke/history --workdir "$work/single"
build-bench/bench_memory --steps 1500 --threads 2
