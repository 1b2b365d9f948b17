#pragma once
// Branch-free helpers that read the same for one double and for a SIMD vector of doubles
// (std::experimental::simd), so a contact law is written once for both.
#include <cmath>
#include <experimental/simd>

namespace pileflow::dem {

namespace stdx = std::experimental;
using Lanes = stdx::native_simd<double>;

inline double choose(bool mask, double a, double b) { return mask ? a : b; }
template <class Abi>
stdx::simd<double, Abi> choose(const stdx::simd_mask<double, Abi>& mask, const stdx::simd<double, Abi>& a,
                               stdx::simd<double, Abi> b) {
  stdx::where(mask, b) = a;
  return b;
}
inline double magnitude(double a) { return std::fabs(a); }
template <class Abi>
stdx::simd<double, Abi> magnitude(const stdx::simd<double, Abi>& a) {
  return stdx::abs(a);
}

// A mask's lanes as bits (lane l in bit l). libstdc++'s simd_mask gives them in one
// instruction (its __to_bitset extension); elsewhere lane by lane, the same bits.
template <class Abi>
unsigned lane_bits(const stdx::simd_mask<double, Abi>& mask) {
#if defined(__GLIBCXX__)
  return static_cast<unsigned>(mask.__to_bitset().to_ulong());
#else
  unsigned bits = 0;
  for (std::size_t l = 0; l < mask.size(); ++l) bits |= static_cast<unsigned>(mask[l]) << l;
  return bits;
#endif
}

// The law's answer for one pair (or a vector of them): the normal force (positive pushes
// the grains apart) and the tangential stiffness k_t, a plain double where the law's k_t
// is the same for every pair.
template <class T, class K>
struct NormalResponse {
  T normal_force;
  K tangential_stiffness;
};

}  // namespace pileflow::dem
