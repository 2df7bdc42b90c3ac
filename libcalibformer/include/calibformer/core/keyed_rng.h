#pragma once
/// @file Counter-keyed random numbers: the stream depends only on (seed, keys...), never on
/// thread timing or on how many numbers other consumers drew. Distributions are written out here
/// (not std::uniform_real_distribution, whose output is implementation-defined), so the same key
/// gives the same bytes with any compiler or standard library.
#include <cstdint>
#include <initializer_list>

namespace calibformer::core {

/// SplitMix64 finaliser: a bijective 64-bit mix.
uint64_t mix64(uint64_t x);

/// xoshiro256** generator seeded from a hash of (seed, keys...).
/// Example: KeyedRng rng(seed, {sequence, frame, element}); double u = rng.uniform(-1.0, 1.0);
class KeyedRng {
 public:
  KeyedRng(uint64_t seed, std::initializer_list<uint64_t> keys);
  uint64_t next_u64();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform();
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n), n > 0.
  uint64_t uniform_index(uint64_t n);
  /// Standard normal (Box-Muller).
  double normal();

 private:
  uint64_t s_[4];
};

}  // namespace calibformer::core
