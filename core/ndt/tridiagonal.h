#pragma once
// Solves a tridiagonal system by forward elimination and back substitution (the Thomas
// algorithm). Stable without pivoting for the Newton matrices of the implicit step, which
// are column diagonally dominant M-matrices (docs/ndt.md).
#include <vector>

namespace pileflow::ndt {

struct Tridiagonal {
  std::vector<double> lower;     // lower[i] multiplies x[i-1]; lower[0] unused
  std::vector<double> diagonal;  // diagonal[i] multiplies x[i]
  std::vector<double> upper;     // upper[i] multiplies x[i+1]; upper[n-1] unused

  explicit Tridiagonal(std::size_t n) : lower(n, 0.0), diagonal(n, 0.0), upper(n, 0.0) {}
  std::size_t size() const { return diagonal.size(); }
};

// Overwrites rhs with x, A x = rhs; scratch is resized to A's size and reused.
void solve_tridiagonal(const Tridiagonal& a, std::vector<double>& rhs, std::vector<double>& scratch);

}  // namespace pileflow::ndt
