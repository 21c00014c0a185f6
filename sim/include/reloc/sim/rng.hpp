#pragma once
// Deterministic random numbers for the simulator. std:: distributions are implementation-defined,
// so everything here is hand-rolled to keep "same seed -> byte-identical output" across builds.
// Per-ray noise uses counter-based hashing (no shared state), so OpenMP scheduling cannot change it.
#include <cmath>
#include <cstdint>

namespace reloc::sim {

constexpr uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Combine keys into one stream id: hash_keys(seed, seq, scan, ...).
constexpr uint64_t hash_keys(uint64_t a, uint64_t b) { return splitmix64(a ^ splitmix64(b + 0x51ED2701ULL)); }
constexpr uint64_t hash_keys(uint64_t a, uint64_t b, uint64_t c) { return hash_keys(hash_keys(a, b), c); }
constexpr uint64_t hash_keys(uint64_t a, uint64_t b, uint64_t c, uint64_t d) {
  return hash_keys(hash_keys(a, b, c), d);
}

inline double u01_from_bits(uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

// Sequential generator (xorshift-free splitmix stream): fine quality for procedural content.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(splitmix64(seed)) {}
  uint64_t next() {
    state_ += 0x9E3779B97F4A7C15ULL;
    return splitmix64(state_);
  }
  double uniform() { return u01_from_bits(next()); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int integer(int lo, int hi) {  // inclusive
    return lo + static_cast<int>(uniform() * static_cast<double>(hi - lo + 1));
  }
  bool chance(double p) { return uniform() < p; }
  double normal() {  // Box-Muller; one value per call keeps the stream simple
    double u1 = uniform();
    double u2 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double normal(double mean, double sd) { return mean + sd * normal(); }

 private:
  uint64_t state_;
};

}  // namespace reloc::sim
