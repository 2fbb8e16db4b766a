// Branch-free selection for the per-return loops of the range image and the local map: whether
// a return is its bin's or cell's first, or nearer, or lower, follows no pattern a branch
// predictor learns, and compilers turn ternaries and std::min/std::max on these values back
// into branches. The masks give the same values, bit for bit.
#pragma once

#include <cstdint>
#include <cstring>

namespace hexguide {

// All ones when `condition` holds, zero otherwise.
inline std::uint32_t select_mask(bool condition) {
  return 0u - static_cast<std::uint32_t>(condition);
}

// `a` where `mask` is all ones, `b` where it is zero.
inline float select_bits(std::uint32_t mask, float a, float b) {
  std::uint32_t x;
  std::uint32_t y;
  std::memcpy(&x, &a, sizeof(x));
  std::memcpy(&y, &b, sizeof(y));
  const std::uint32_t bits = (x & mask) | (y & ~mask);
  float out;
  std::memcpy(&out, &bits, sizeof(out));
  return out;
}

inline std::int32_t select_bits(std::uint32_t mask, std::int32_t a, std::int32_t b) {
  return static_cast<std::int32_t>((static_cast<std::uint32_t>(a) & mask) |
                                   (static_cast<std::uint32_t>(b) & ~mask));
}

}  // namespace hexguide
