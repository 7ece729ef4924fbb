#pragma once
/// Seed mixing shared by every derived generator seed (noise realisations,
/// benchmark repeats, training epochs): splitmix64 (Steele, Lea, Flood 2014).
#include <cstdint>

namespace dvlinit {

/// The golden-ratio increment of splitmix64.
inline constexpr std::uint64_t kSplitMixGamma = 0x9E3779B97F4A7C15ull;

/// One splitmix64 step: x + gamma, then the finalizer.
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += kSplitMixGamma;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace dvlinit
