#include "hexguide/range_image.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hexguide/bit_select.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A monotone stand-in for the azimuth, the "diamond angle" in [0, 4): one division and no
// trigonometry per return. Bins uniform in it are at most 1.42x wider than the mean (at the
// diagonals) and 0.71x narrower (on the axes) in true angle.
inline double diamond_angle(double dx, double dy) {
  const double sum = std::fabs(dx) + std::fabs(dy);
  if (sum == 0.0) {
    return 0.0;
  }
  const double t = dy / sum;  // in [-1, 1]
  return dx >= 0.0 ? (dy >= 0.0 ? t : 4.0 + t) : 2.0 - t;
}

}  // namespace

RangeImage::RangeImage(const RangeImageLayout& layout) : layout_(layout) {
  if (layout.azimuth_bins < 8 || layout.elevation_bins < 1 || !(layout.max_tan > layout.min_tan) ||
      !std::isfinite(layout.min_tan) || !std::isfinite(layout.max_tan)) {
    throw std::invalid_argument(
        "range image layout: >= 8 azimuth bins, >= 1 elevation bin, "
        "finite min_tan < max_tan");
  }
  tan_scale_ = layout.elevation_bins / (layout.max_tan - layout.min_tan);
  bins_image_.assign(static_cast<std::size_t>(layout.azimuth_bins) *
                         static_cast<std::size_t>(layout.elevation_bins),
                     Bin{});
}

void RangeImage::clear() {
  // Only the bins the last build set (a scan fills a fraction of them).
  for (std::size_t k = 0; k < used_count_; ++k) {
    bins_image_[static_cast<std::size_t>(used_[k])] = Bin{};
  }
  used_count_ = 0;
  empty_ = true;
}

int RangeImage::azimuth_bin(double dx, double dy) const {
  const int bin = static_cast<int>(diamond_angle(dx, dy) * (0.25 * layout_.azimuth_bins));
  return std::min(std::max(bin, 0), layout_.azimuth_bins - 1);
}

void RangeImage::build(const float* xyz, std::size_t n, double sx, double sy, double sz) {
  clear();
  sx_ = sx;
  sy_ = sy;
  sz_ = sz;
  // Two passes: the bin of every return in a branch-free single-precision loop, which the
  // compiler vectorises (this file is built without errno and trapping semantics for it;
  // cpp/CMakeLists.txt), then the scatter of the shortest range per bin.
  bins_.resize(n);
  ranges_.resize(n);
  const auto fx = static_cast<float>(sx);
  const auto fy = static_cast<float>(sy);
  const auto fz = static_cast<float>(sz);
  const auto low = static_cast<float>(layout_.min_tan);
  const auto scale = static_cast<float>(tan_scale_);
  const auto rows = static_cast<float>(layout_.elevation_bins);
  const auto quarter = static_cast<float>(0.25 * layout_.azimuth_bins);
  const auto last_col = static_cast<float>(layout_.azimuth_bins - 1);
  const int width = layout_.azimuth_bins;
  // Structure of arrays first: the interleaved loads do not vectorise.
  soa_.resize(3 * n);
  float* __restrict ex = soa_.data();
  float* __restrict ey = ex + n;
  float* __restrict ez = ey + n;
  for (std::size_t i = 0; i < n; ++i) {
    ex[i] = xyz[3 * i] - fx;
    ey[i] = xyz[3 * i + 1] - fy;
    ez[i] = xyz[3 * i + 2] - fz;
  }
  std::int32_t* __restrict bin_out = bins_.data();
  float* __restrict range_out = ranges_.data();
  for (std::size_t i = 0; i < n; ++i) {
    const float dx = ex[i];
    const float dy = ey[i];
    const float dz = ez[i];
    const float r = std::sqrt(dx * dx + dy * dy);
    const float row = (dz / r - low) * scale;
    const float t = dy / (std::fabs(dx) + std::fabs(dy));
    const float diamond = dx >= 0.0f ? (dy >= 0.0f ? t : 4.0f + t) : 2.0f - t;
    const float col = std::min(diamond * quarter, last_col);
    // NaN (a return on the sensor's axis, a non-finite point) fails every comparison.
    const bool ok = r > 1e-6f && row >= 0.0f && row < rows && col >= 0.0f;
    bin_out[i] = ok ? static_cast<int>(row) * width + static_cast<int>(col) : -1;
    range_out[i] = r;
  }
  const std::int32_t* bin = bins_.data();
  const float* range = ranges_.data();
  empty_ = n == 0;
  // Whether a return is a bin's first or nearer than its last follows no pattern a branch
  // predictor could learn: a bin's index is appended to used_ always and kept by advancing the
  // count only for a first return, and the bin is updated without a branch.
  if (used_.size() < n) {
    used_.resize(n);
  }
  std::int32_t* __restrict used = used_.data();
  std::size_t n_used = 0;
  Bin* bins = bins_image_.data();
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t index = bin[i];
    if (index < 0) {
      continue;
    }
    Bin& cell = bins[index];
    // The sign bit of the index says whether the bin is still empty; the bin is replaced
    // through a mask (a compiler turns selects on it back into branches).
    const auto first = static_cast<std::uint32_t>(cell.index) >> 31;
    used[n_used] = index;
    n_used += first;
    const std::uint32_t take = select_mask((first != 0) | (range[i] < cell.range));
    cell.range = select_bits(take, range[i], cell.range);
    cell.index = select_bits(take, static_cast<std::int32_t>(i), cell.index);
  }
  used_count_ = n_used;
}

bool RangeImage::seen_through(double x, double y, double half, double bottom, double top,
                              double margin) const {
  if (empty_ || !(top > bottom)) {
    return false;
  }
  const double dx = x - sx_;
  const double dy = y - sy_;
  const double d = std::sqrt(dx * dx + dy * dy);
  if (!(d > 2.0 * half)) {
    return false;  // the sensor is (nearly) over the cell: its rays do not cross the column
  }
  // Rays whose height at the cell's centre lies within the column.
  const double t_low = (bottom - sz_) / d;
  const double t_high = (top - sz_) / d;
  const int row_lo = static_cast<int>(std::ceil((t_low - layout_.min_tan) * tan_scale_));
  const int row_hi = static_cast<int>(std::floor((t_high - layout_.min_tan) * tan_scale_)) - 1;
  const int first_row = std::max(row_lo, 0);
  const int last_row = std::min(row_hi, layout_.elevation_bins - 1);
  if (first_row > last_row) {
    return false;
  }
  // The bins whose azimuth lies well inside the cell's angular extent, at least the one at its
  // centre.
  const int cols = layout_.azimuth_bins;
  const int centre = azimuth_bin(dx, dy);
  // The widest a bin can be in true angle (see diamond_angle).
  const double bin_width = std::sqrt(2.0) * 2.0 * kPi / cols;
  const int spread = static_cast<int>(0.7 * (half / d) / bin_width);
  const double beyond = d + half + margin;
  const double inside = d - half - margin;
  bool through = false;
  for (int row = first_row; row <= last_row; ++row) {
    const Bin* line = bins_image_.data() + static_cast<std::size_t>(row) * cols;
    for (int k = -spread; k <= spread; ++k) {
      const int col = (centre + k + cols) % cols;
      if (line[col].index < 0) {
        continue;  // no return in this bin
      }
      const double r = line[col].range;
      if (r >= inside && r < beyond) {
        return false;  // a ray of the column ended in the cell: something is there
      }
      through = through || r >= beyond;
    }
  }
  return through;
}

}  // namespace hexguide
