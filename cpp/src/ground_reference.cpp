#include "hexguide/ground_reference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace hexguide {

void GroundReference::reset(Eigen::Index nx, Eigen::Index ny, double cell) {
  if (nx < 1 || ny < 1 || !(cell > 0.0) || !std::isfinite(cell)) {
    throw std::invalid_argument("ground reference: nx, ny >= 1 and a finite cell > 0");
  }
  nx_ = nx;
  ny_ = ny;
  cell_ = cell;
  const auto size = static_cast<std::size_t>(nx * ny);
  lowest_.assign(size, std::numeric_limits<float>::infinity());
  reference_.resize(size);
}

namespace {

// One sweep of the chamfer transform in the direction of increasing rows: each row first takes
// the row before it (axial and diagonal steps; independent of its own values, so vectorised),
// then runs a minimum along itself; the backward sweep (forward = false) goes up the rows and
// along each row from the right.
void sweep(float* r, Eigen::Index nx, Eigen::Index ny, float axial, float diagonal, bool forward) {
  for (Eigen::Index k = 0; k < ny; ++k) {
    const Eigen::Index y = forward ? k : ny - 1 - k;
    float* row = r + y * nx;
    if (k > 0) {
      const float* prev = forward ? row - nx : row + nx;
      if (nx == 1) {
        row[0] = std::min(row[0], prev[0] + axial);
      } else {
        row[0] = std::min(row[0], std::min(prev[0] + axial, prev[1] + diagonal));
        for (Eigen::Index x = 1; x + 1 < nx; ++x) {
          row[x] = std::min(std::min(row[x], prev[x] + axial),
                            std::min(prev[x - 1] + diagonal, prev[x + 1] + diagonal));
        }
        row[nx - 1] =
            std::min(row[nx - 1], std::min(prev[nx - 1] + axial, prev[nx - 2] + diagonal));
      }
    }
    if (forward) {
      for (Eigen::Index x = 1; x < nx; ++x) {
        row[x] = std::min(row[x], row[x - 1] + axial);
      }
    } else {
      for (Eigen::Index x = nx - 1; x-- > 0;) {
        row[x] = std::min(row[x], row[x + 1] + axial);
      }
    }
  }
}

}  // namespace

void GroundReference::solve(double max_slope) {
  if (!(max_slope >= 0.0) || !std::isfinite(max_slope)) {
    throw std::invalid_argument("max_slope must be finite and >= 0");
  }
  const auto axial = static_cast<float>(max_slope * cell_);
  const auto diagonal = static_cast<float>(max_slope * cell_ * std::sqrt(2.0));
  std::copy(lowest_.begin(), lowest_.end(), reference_.begin());
  sweep(reference_.data(), nx_, ny_, axial, diagonal, true);
  sweep(reference_.data(), nx_, ny_, axial, diagonal, false);
}

}  // namespace hexguide
