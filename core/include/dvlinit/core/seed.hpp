#pragma once
/// Every derived generator seed (noise realisations, benchmark repeats, training epochs and
/// steps) is mixed here: splitmix64 (Steele, Lea, Flood 2014) over the run seed and the
/// indices, strings by FNV-1a. The formulas fix the committed results: do not change them.
#include <cstdint>
#include <string>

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

/// FNV-1a (64 bit) of a string: names (ETCs, roles) in seed derivations.
inline std::uint64_t fnv1a64(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

/// Seed of repeat r of a benchmark run.
inline std::uint64_t repeat_seed(std::uint64_t run_seed, int repeat) {
  return splitmix64(run_seed + kSplitMixGamma * static_cast<std::uint64_t>(repeat));
}

/// Seed of one training epoch's shuffle and weights' generator.
inline std::uint64_t epoch_seed(int seed, int epoch) {
  // seed * gamma + epoch + 1 before the finalizer (splitmix64 adds gamma itself).
  return splitmix64(static_cast<std::uint64_t>(seed) * kSplitMixGamma +
                    static_cast<std::uint64_t>(epoch) + 1 - kSplitMixGamma);
}

/// Seed of a rank's generator (dropout) at one step of a data-parallel run: a stream of its own
/// per rank and step, so that a run resumed at a step needs no generator state.
inline std::uint64_t step_seed(int seed, int epoch, std::int64_t step, int rank) {
  return splitmix64(epoch_seed(seed, epoch) ^
                    splitmix64(static_cast<std::uint64_t>(step) * kSplitMixGamma +
                               static_cast<std::uint64_t>(rank)));
}

/// Seed of the generator that draws simulated vehicle `id` (its scenario, speeds, lever arm).
inline std::uint64_t vehicle_draw_seed(std::uint64_t seed, int id) {
  return seed * kSplitMixGamma + static_cast<std::uint64_t>(id);
}

/// Seed of the simulation of vehicle `id` (its trajectory's own generators).
inline std::uint64_t vehicle_sim_seed(std::uint64_t seed, int id) {
  return seed * 1000003ULL + static_cast<std::uint64_t>(id);
}

}  // namespace dvlinit
