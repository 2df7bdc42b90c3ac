#include "calibformer/core/keyed_rng.h"

#include <cmath>

namespace calibformer::core {

uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

KeyedRng::KeyedRng(uint64_t seed, std::initializer_list<uint64_t> keys) {
  uint64_t h = mix64(seed ^ 0x6A09E667F3BCC909ULL);
  for (const uint64_t k : keys) h = mix64(h ^ mix64(k + 0x3C6EF372FE94F82BULL));
  for (auto& s : s_) {
    h = mix64(h);
    s = h;
  }
}

uint64_t KeyedRng::next_u64() {
  const auto rotl = [](uint64_t x, int k) { return (x << k) | (x >> (64 - k)); };
  const uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double KeyedRng::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

uint64_t KeyedRng::uniform_index(uint64_t n) {
  // Lemire's multiply-shift; the tiny bias (< n / 2^64) does not matter here.
  __extension__ using u128 = unsigned __int128;  // GCC/Clang extension, not ISO C++
  return static_cast<uint64_t>((static_cast<u128>(next_u64()) * n) >> 64);
}

double KeyedRng::normal() {
  const double u1 = 1.0 - uniform();  // (0, 1]
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace calibformer::core
