#include "hexguide/ground_memory.hpp"

#include <algorithm>
#include <stdexcept>

namespace hexguide {

void GroundMemory::configure(Eigen::Index n, int max_age) {
  if (n < 1 || max_age < 0) {
    throw std::invalid_argument("ground memory: n >= 1 and max_age >= 0");
  }
  n_ = n;
  max_age_ = max_age;
  cells_.assign(static_cast<std::size_t>(n * n), Cell{});
  spare_.assign(cells_.size(), Cell{});
  clear();
}

void GroundMemory::clear() {
  std::fill(cells_.begin(), cells_.end(), Cell{});
  bias_ = 0.0f;
  placed_ = false;
}

void GroundMemory::place(std::int64_t x0, std::int64_t y0, std::int64_t scan) {
  scan_ = static_cast<std::int32_t>(scan);
  if (placed_ && (x0 != x0_ || y0 != y0_)) {
    const std::int64_t dx = x0 - x0_;
    const std::int64_t dy = y0 - y0_;
    std::fill(spare_.begin(), spare_.end(), Cell{});
    // The rows and columns both windows share keep their memory.
    const std::int64_t lo_x = std::max<std::int64_t>(0, dx);
    const std::int64_t hi_x = std::min<std::int64_t>(n_, n_ + dx);
    const std::int64_t lo_y = std::max<std::int64_t>(0, dy);
    const std::int64_t hi_y = std::min<std::int64_t>(n_, n_ + dy);
    for (std::int64_t y = lo_y; y < hi_y; ++y) {
      for (std::int64_t x = lo_x; x < hi_x; ++x) {
        spare_[static_cast<std::size_t>((y - dy) * n_ + (x - dx))] =
            cells_[static_cast<std::size_t>(y * n_ + x)];
      }
    }
    cells_.swap(spare_);
  }
  x0_ = x0;
  y0_ = y0;
  placed_ = true;
}

}  // namespace hexguide
