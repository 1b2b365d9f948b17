#include "core/ndt/tridiagonal.h"

#include <cassert>

namespace pileflow::ndt {

void solve_tridiagonal(const Tridiagonal& a, std::vector<double>& rhs, std::vector<double>& scratch) {
  const std::size_t n = a.size();
  assert(rhs.size() == n && n > 0);
  scratch.resize(n);
  std::vector<double>& upper_eliminated = scratch;
  double pivot = a.diagonal[0];
  upper_eliminated[0] = a.upper[0] / pivot;
  rhs[0] /= pivot;
  for (std::size_t i = 1; i < n; ++i) {
    pivot = a.diagonal[i] - a.lower[i] * upper_eliminated[i - 1];
    upper_eliminated[i] = a.upper[i] / pivot;
    rhs[i] = (rhs[i] - a.lower[i] * rhs[i - 1]) / pivot;
  }
  for (std::size_t i = n - 1; i-- > 0;) rhs[i] -= upper_eliminated[i] * rhs[i + 1];
}

}  // namespace pileflow::ndt
