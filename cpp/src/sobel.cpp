#include "hexguide/sobel.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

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
}

void check_thresholds(float q_th, float s_th) {
  if (std::isnan(q_th) || std::isnan(s_th)) {
    throw std::invalid_argument("q_th and s_th must not be NaN");
  }
}

// An unknown cell is never an obstacle, whatever gradient a caller supplies for it.
inline bool known(float q) { return q == q; }

// NaN anywhere in the stencil propagates through the sums (every neighbour has a non-zero
// weight in gx or gy; the centre enters through 0 * b1), so no branch is needed per cell.
inline float slope(float a0, float a1, float a2, float b0, float b1, float b2, float c0, float c1,
                   float c2, float scale) {
  const float gx = (a2 + 2.0f * b2 + c2) - (a0 + 2.0f * b0 + c0);
  const float gy = (c0 + 2.0f * c1 + c2) - (a0 + 2.0f * a1 + a2);
  return std::sqrt(gx * gx + gy * gy) * scale + 0.0f * b1;
}

// One row: a, b, c are the rows above, at and below (repeated at the border). The interior is
// an Eigen array expression so that the square root is vectorised (a scalar std::sqrt loop is
// not, because of errno); the binary row is a second, branch-free pass over the written slopes.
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
  if (nx > 2) {
    using Row = Eigen::Map<const Eigen::ArrayXf>;
    const Eigen::Index m = nx - 2;
    const Row a0(a, m), a1(a + 1, m), a2(a + 2, m);
    const Row b0(b, m), b1(b + 1, m), b2(b + 2, m);
    const Row c0(c, m), c1(c + 1, m), c2(c + 2, m);
    Eigen::Map<Eigen::ArrayXf> s(grad + 1, m);
    s = (((a2 + 2.0f * b2 + c2) - (a0 + 2.0f * b0 + c0)).square() +
         ((c0 + 2.0f * c1 + c2) - (a0 + 2.0f * a1 + a2)).square())
                .sqrt() *
            scale +
        0.0f * b1;
  }
  if (!kBinarize) {
    return 0;
  }
  std::size_t count = 0;
  for (Eigen::Index j = 0; j < nx; ++j) {
    const bool obstacle = known(b[j]) & ((b[j] > q_th) | (grad[j] > s_th));
    out[j] = static_cast<std::uint8_t>(obstacle);
    count += static_cast<std::size_t>(obstacle);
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
      const bool obstacle = known(q[j]) & ((q[j] > q_th) | (s[j] > s_th));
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
