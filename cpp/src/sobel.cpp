#include "hexguide/sobel.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace hexguide {
namespace {

void check_same_shape(const ConstElevationRef& elevation, Eigen::Index rows, Eigen::Index cols,
                      const char* what) {
  if (rows != elevation.rows() || cols != elevation.cols()) {
    throw std::invalid_argument(std::string(what) + " must have the shape of elevation");
  }
}

void check_resolution(double resolution) {
  if (!std::isfinite(resolution) || resolution <= 0.0) {
    throw std::invalid_argument("resolution must be finite and > 0");
  }
  // The float scale 1 / (8 res) must be finite too: an infinite one turns a flat, known stencil
  // into 0 * inf = NaN, which would read as unknown.
  if (!std::isfinite(static_cast<float>(1.0 / (8.0 * resolution)))) {
    throw std::invalid_argument("resolution is too small: 1 / (8 resolution) overflows a float");
  }
}

void check_thresholds(float q_th, float s_th) {
  if (std::isnan(q_th) || std::isnan(s_th)) {
    throw std::invalid_argument("q_th and s_th must not be NaN");
  }
}

constexpr Eigen::Index kBlock = 64;

inline bool known(float q) { return q == q; }

// Eq. 24 as an OR of height and slope; an unknown cell is never an obstacle, whatever gradient a
// caller supplies for it. Branch-free: the outcome is data, not a predictable pattern.
inline bool obstacle_cell(float q, float s, float q_th, float s_th) {
  return known(q) & ((q > q_th) | (s > s_th));
}

// NaN anywhere in the stencil propagates through the sums (every neighbour has a non-zero
// weight in gx or gy; the centre enters through 0 * b1), so no branch is needed per cell.
inline float slope(float a0, float a1, float a2, float b0, float b1, float b2, float c0, float c1,
                   float c2, float scale) {
  const float gx = (a2 + 2.0f * b2 + c2) - (a0 + 2.0f * b0 + c0);
  const float gy = (c0 + 2.0f * c1 + c2) - (a0 + 2.0f * a1 + a2);
  return std::sqrt(gx * gx + gy * gy) * scale + 0.0f * b1;
}

// The stencil over cells [0, m) of a row segment (a, b, c point at its first cell; cells -1
// and m are read too). `Length` is Eigen::Index or a std::integral_constant.
template <typename Length>
void stencil_block(const float* a, const float* b, const float* c, Length m, float scale,
                   float* grad) {
  constexpr Eigen::Index kMax = kBlock + 2;
  float v[kMax];
  float d[kMax];
  for (Eigen::Index k = 0; k < m + 2; ++k) {
    v[k] = a[k - 1] + 2.0f * b[k - 1] + c[k - 1];
    d[k] = c[k - 1] - a[k - 1];
  }
  for (Eigen::Index k = 0; k < m; ++k) {
    const float gx = v[k + 2] - v[k];
    const float gy = d[k] + 2.0f * d[k + 1] + d[k + 2];
    grad[k] = gx * gx + gy * gy + 0.0f * b[k];
  }
  Eigen::Map<Eigen::ArrayXf> block(grad, static_cast<Eigen::Index>(m));
  block = block.sqrt() * scale;
}

// One row: a, b, c are the rows above, at and below (repeated at the border); the binary row is
// a second, branch-free pass over the written slopes.
template <bool kBinarize>
std::size_t process_row(const float* a, const float* b, const float* c, Eigen::Index nx,
                        float scale, float q_th, float s_th, float* grad, std::uint8_t* out) {
  if (nx == 1) {
    grad[0] = slope(a[0], a[0], a[0], b[0], b[0], b[0], c[0], c[0], c[0], scale);
  } else {
    grad[0] = slope(a[0], a[0], a[1], b[0], b[0], b[1], c[0], c[0], c[1], scale);
    const Eigen::Index l = nx - 1;
    grad[l] = slope(a[l - 1], a[l], a[l], b[l - 1], b[l], b[l], c[l - 1], c[l], c[l], scale);
  }
  // The interior in blocks: a block whose centre cells are all unknown has no gradient, and
  // most of a fine grid is unknown, so it is written as NaN without evaluating the stencil.
  // Known blocks use the separable form of the kernels: column sums v = a + 2b + c and column
  // differences d = c - a, then gx = v[j+1] - v[j-1] and gy = d[j-1] + 2d[j] + d[j+1]; the
  // squared magnitude is a plain (auto-vectorised) loop and the square root an Eigen array
  // operation, because a scalar std::sqrt loop is not vectorised (errno).
  std::size_t count = 0;
  auto binarize_span = [&](Eigen::Index j0, Eigen::Index m) {
    if (kBinarize) {
      for (Eigen::Index j = j0; j < j0 + m; ++j) {
        const bool obstacle = obstacle_cell(b[j], grad[j], q_th, s_th);
        out[j] = static_cast<std::uint8_t>(obstacle);
        count += static_cast<std::size_t>(obstacle);
      }
    }
  };
  for (Eigen::Index j0 = 1; j0 + 1 < nx; j0 += kBlock) {
    const Eigen::Index m = std::min(kBlock, nx - 1 - j0);
    int n_known = 0;
    for (Eigen::Index k = 0; k < m; ++k) {
      n_known += static_cast<int>(known(b[j0 + k]));
    }
    if (n_known == 0) {
      std::fill(grad + j0, grad + j0 + m, std::numeric_limits<float>::quiet_NaN());
      if (kBinarize) {
        std::fill(out + j0, out + j0 + m, std::uint8_t{0});
      }
      continue;
    }
    // Full blocks with a compile-time length, so the loops need no remainder handling.
    if (m == kBlock) {
      stencil_block(a + j0, b + j0, c + j0, std::integral_constant<Eigen::Index, kBlock>(), scale,
                    grad + j0);
    } else {
      stencil_block(a + j0, b + j0, c + j0, m, scale, grad + j0);
    }
    binarize_span(j0, m);
  }
  binarize_span(0, 1);
  if (nx > 1) {
    binarize_span(nx - 1, 1);
  }
  return count;
}

template <bool kBinarize>
std::size_t run(const ConstElevationRef& elevation, double resolution, float q_th, float s_th,
                ElevationRef gradient, std::uint8_t* binary, Eigen::Index binary_stride) {
  const Eigen::Index ny = elevation.rows();
  const Eigen::Index nx = elevation.cols();
  if (ny == 0 || nx == 0) {
    return 0;
  }
  const auto scale = static_cast<float>(1.0 / (8.0 * resolution));
  const float* q = elevation.data();
  const Eigen::Index qs = elevation.outerStride();
  float* g = gradient.data();
  const Eigen::Index gs = gradient.outerStride();
  std::size_t count = 0;
  for (Eigen::Index i = 0; i < ny; ++i) {
    const Eigen::Index up = i > 0 ? i - 1 : 0;
    const Eigen::Index down = i + 1 < ny ? i + 1 : ny - 1;
    count += process_row<kBinarize>(q + up * qs, q + i * qs, q + down * qs, nx, scale, q_th, s_th,
                                    g + i * gs, kBinarize ? binary + i * binary_stride : nullptr);
  }
  return count;
}

}  // namespace

void sobel_gradient(const ConstElevationRef& elevation, double resolution, ElevationRef gradient) {
  check_resolution(resolution);
  check_same_shape(elevation, gradient.rows(), gradient.cols(), "gradient");
  run<false>(elevation, resolution, 0.0f, 0.0f, gradient, nullptr, 0);
}

std::size_t binarize(const ConstElevationRef& elevation, const ConstElevationRef& gradient,
                     float q_th, float s_th, BinaryRef binary) {
  check_thresholds(q_th, s_th);
  check_same_shape(elevation, gradient.rows(), gradient.cols(), "gradient");
  check_same_shape(elevation, binary.rows(), binary.cols(), "binary");
  std::size_t count = 0;
  for (Eigen::Index i = 0; i < elevation.rows(); ++i) {
    const float* q = elevation.data() + i * elevation.outerStride();
    const float* s = gradient.data() + i * gradient.outerStride();
    std::uint8_t* out = binary.data() + i * binary.outerStride();
    for (Eigen::Index j = 0; j < elevation.cols(); ++j) {
      const bool obstacle = obstacle_cell(q[j], s[j], q_th, s_th);
      out[j] = static_cast<std::uint8_t>(obstacle);
      count += static_cast<std::size_t>(obstacle);
    }
  }
  return count;
}

std::size_t gradient_and_binarize(const ConstElevationRef& elevation, double resolution, float q_th,
                                  float s_th, ElevationRef gradient, BinaryRef binary) {
  check_resolution(resolution);
  check_thresholds(q_th, s_th);
  check_same_shape(elevation, gradient.rows(), gradient.cols(), "gradient");
  check_same_shape(elevation, binary.rows(), binary.cols(), "binary");
  return run<true>(elevation, resolution, q_th, s_th, gradient, binary.data(),
                   binary.outerStride());
}

}  // namespace hexguide
