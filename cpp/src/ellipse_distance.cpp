#include "hexguide/ellipse_distance.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace hexguide {
namespace {

// Newton from the lower bound converges quadratically once near the root; from next to the pole
// (inside, close to the major axis) the offset from the pole grows by ~1.5x per step, so 28
// decades take ~160 steps.
constexpr int kNewtonIterations = 200;
// F is a sum of squares minus one: 1e-15 is a relative 5e-16 on the nearest point.
constexpr double kConverged = 1e-15;

struct FrameDistance {
  double distance;
  double nx;  // outward normal in the ellipse frame, first quadrant
  double ny;
};

// Nearest boundary point of the ellipse x^2/a^2 + y^2/b^2 = 1 (a >= b > 0) to (u, v), u, v >= 0.
FrameDistance first_quadrant(double a, double b, double u, double v) {
  const double a2 = a * a;
  const double b2 = b * b;
  if (a == b) {
    const double r = std::hypot(u, v);
    if (r == 0.0) {
      return {-a, 0.0, 1.0};
    }
    return {r - a, u / r, v / r};
  }
  // Coordinates within 1e-12 of an axis are put on it: off-axis, Newton would start next to the
  // pole of F and take long to creep out of it, and the distance changes by a relative 1e-12 at
  // most.
  if (v <= 1e-12 * b) {
    v = 0.0;
  }
  if (u <= 1e-12 * a) {
    u = 0.0;
  }
  if (v == 0.0) {
    // On the major axis: inside and close to the centre the nearest points leave the axis (the
    // evolute's cusp is at a - b^2 / a); otherwise the vertex is nearest.
    const double cusp = a - b2 / a;
    if (u < cusp) {
      const double x = a2 * u / (a2 - b2);
      const double y = b * std::sqrt(std::max(0.0, 1.0 - (x / a) * (x / a)));
      const double nx = x / a2;
      const double ny = y / b2;
      const double norm = std::hypot(nx, ny);
      return {-std::hypot(u - x, y), nx / norm, ny / norm};
    }
    return {u - a, 1.0, 0.0};
  }
  if (u == 0.0) {
    return {v - b, 0.0, 1.0};
  }
  const double au = a * u;
  const double bv = b * v;
  const double gap2 = a2 - b2;
  // In the variable s = t + b^2 (> 0): near the pole the offset s is tiny, and t + b^2 would
  // lose it to cancellation. Each term of F alone reaches 1 at these points, so both are <= the
  // root.
  double sv = std::max(bv, au - gap2);
  for (int iteration = 0; iteration < kNewtonIterations; ++iteration) {
    const double p = au / (sv + gap2);
    const double q = bv / sv;
    const double f = p * p + q * q - 1.0;
    if (!(f > kConverged)) {
      break;
    }
    const double df = -2.0 * (p * p / (sv + gap2) + q * q / sv);
    const double next = sv - f / df;
    if (!(next > sv)) {
      break;
    }
    sv = next;
  }
  const double t = sv - b2;
  const double x = a2 * u / (sv + gap2);
  const double y = b2 * v / sv;
  const double nx = x / a2;
  const double ny = y / b2;
  const double norm = std::hypot(nx, ny);
  const double gap = std::hypot(u - x, v - y);
  return {t >= 0.0 ? gap : -gap, nx / norm, ny / norm};
}

}  // namespace

EllipseDistance ellipse_distance(double px, double py, double cx, double cy, double a, double b,
                                 double theta) {
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  const double rx = px - cx;
  const double ry = py - cy;
  double xi = c * rx + s * ry;
  double eta = c * ry - s * rx;
  const bool swapped = a < b;
  if (swapped) {
    std::swap(a, b);
    std::swap(xi, eta);
  }
  const FrameDistance d = first_quadrant(a, b, std::fabs(xi), std::fabs(eta));
  double nxi = std::copysign(d.nx, xi);
  double neta = eta < 0.0 ? -d.ny : d.ny;
  if (swapped) {
    std::swap(nxi, neta);
  }
  EllipseDistance out;
  out.distance = d.distance;
  out.normal_x = c * nxi - s * neta;
  out.normal_y = s * nxi + c * neta;
  return out;
}

}  // namespace hexguide
