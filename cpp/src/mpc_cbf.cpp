#include "hexguide/mpc_cbf.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "hexguide/ellipse_distance.hpp"

namespace hexguide {
namespace {

// Eq. 19 and its gradient with respect to the point.
void paper_barrier(double px, double py, const double* e, double d_safe, double tiny, double& value,
                   double& gx, double& gy) {
  const double c = std::cos(e[4]);
  const double s = std::sin(e[4]);
  const double rx = px - e[0];
  const double ry = py - e[1];
  const double rn = std::hypot(rx, ry);
  if (rn < tiny) {
    value = -e[2] - d_safe;
    gx = c;
    gy = s;
    return;
  }
  const double xi = c * rx + s * ry;
  const double eta = c * ry - s * rx;
  const double ia2 = 1.0 / (e[2] * e[2]);
  const double ib2 = 1.0 / (e[3] * e[3]);
  const double g = std::sqrt(xi * xi * ia2 + eta * eta * ib2);
  const double inv_g = 1.0 / g;
  value = rn * (1.0 - inv_g) - d_safe;
  const double mx = xi * ia2;
  const double my = eta * ib2;
  const double scale = rn * inv_g * inv_g * inv_g;
  const double radial = (1.0 - inv_g) / rn;
  gx = radial * rx + scale * (c * mx - s * my);
  gy = radial * ry + scale * (s * mx + c * my);
}

// ellipse_cbf with `stride` gradient entries per row: 3, or 4 with dh/dpsi_k last.
void barrier_values(const double* states, std::size_t steps, const double* ellipses,
                    std::size_t count, double d_safe, const CbfPoint& point, double* h,
                    double* grad, std::size_t stride) {
  constexpr double kTiny = 1e-12;
  for (std::size_t k = 0; k < steps; ++k) {
    const double* st = states + 3 * k;
    double px = st[0];
    double py = st[1];
    double ch = 0.0;
    double sh = 0.0;
    double cp = 0.0;
    double sp = 0.0;
    if (point.user) {
      const double heading = st[2] + point.cane_angle;
      ch = std::cos(heading);
      sh = std::sin(heading);
      px -= point.s * ch;
      py -= point.s * sh;
      if (point.length != 0.0) {
        cp = std::cos(point.headings[k]);
        sp = std::sin(point.headings[k]);
        px -= point.length * cp;
        py -= point.length * sp;
      }
    }
    for (std::size_t j = 0; j < count; ++j) {
      const std::size_t idx = j * steps + k;
      const double* e = ellipses + 5 * idx;
      double value = 0.0;
      double gx = 0.0;
      double gy = 0.0;
      if (point.barrier == BarrierKind::kDistance) {
        const EllipseDistance d = ellipse_distance(px, py, e[0], e[1], e[2], e[3], e[4]);
        value = d.distance - d_safe;
        gx = d.normal_x;
        gy = d.normal_y;
      } else {
        paper_barrier(px, py, e, d_safe, kTiny, value, gx, gy);
      }
      h[idx] = value;
      double* out = grad + stride * idx;
      out[0] = gx;
      out[1] = gy;
      // d p_user / d theta = s (sin, -cos) of heading + cane angle; the robot's centre and the
      // user's heading psi_k do not move with it
      out[2] = point.user ? point.s * (gx * sh - gy * ch) : 0.0;
      if (stride == 4) {
        // d p_user / d psi_k = length (sin, -cos) of psi_k
        out[3] = point.length * (gx * sp - gy * cp);
      }
    }
  }
}

}  // namespace

std::size_t cbf_row_width(const CbfPoint& point) {
  if (!point.user) {
    return 2;
  }
  return point.heading_variable && point.length != 0.0 ? 4 : 3;
}

void ellipse_cbf(const double* states, std::size_t steps, const double* ellipses, std::size_t count,
                 double d_safe, const CbfPoint& point, double* h, double* grad) {
  barrier_values(states, steps, ellipses, count, d_safe, point, h, grad, 3);
}

void cbf_rows(const double* states, std::size_t horizon, const double* ellipses, std::size_t count,
              std::size_t slots, double d_safe, const CbfPoint& point, double beta, double margin,
              double infinity, double* next, double* prev, double* lower) {
  const std::size_t z = horizon;
  const std::size_t steps = z + 1;
  const std::size_t width = cbf_row_width(point);
  const std::size_t stride = width == 4 ? 4 : 3;
  const std::size_t n_prev = z > 0 ? z - 1 : 0;
  std::vector<double> h(count * steps);
  std::vector<double> grad(count * steps * stride);
  barrier_values(states, steps, ellipses, count, d_safe, point, h.data(), grad.data(), stride);
  const double keep = 1.0 - beta;
  std::vector<double> gx(steps);
  for (std::size_t j = 0; j < count; ++j) {
    const double* hj = h.data() + j * steps;
    const double* gj = grad.data() + j * steps * stride;
    for (std::size_t k = 0; k < steps; ++k) {
      double dot = 0.0;
      for (std::size_t c = 0; c < std::min<std::size_t>(width, 3); ++c) {
        dot += gj[stride * k + c] * states[3 * k + c];
      }
      if (width == 4) {
        dot += gj[stride * k + 3] * point.headings[k];
      }
      gx[k] = dot;
    }
    double* nj = next + j * z * width;
    double* pj = prev + j * n_prev * width;
    double* lj = lower + j * z;
    for (std::size_t k = 0; k < z; ++k) {
      for (std::size_t c = 0; c < width; ++c) {
        nj[k * width + c] = gj[stride * (k + 1) + c];
      }
      double bound = gx[k + 1] - hj[k + 1] + margin;
      if (k == 0) {
        bound += keep * hj[0];
      } else {
        bound += keep * (hj[k] - gx[k]);
        for (std::size_t c = 0; c < width; ++c) {
          pj[(k - 1) * width + c] = -keep * gj[stride * k + c];
        }
      }
      lj[k] = bound;
    }
  }
  for (std::size_t j = count; j < slots; ++j) {
    std::fill(next + j * z * width, next + (j + 1) * z * width, 0.0);
    std::fill(prev + j * n_prev * width, prev + (j + 1) * n_prev * width, 0.0);
    std::fill(lower + j * z, lower + (j + 1) * z, -infinity);
  }
}

}  // namespace hexguide
