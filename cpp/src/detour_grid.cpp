#include "hexguide/detour_grid.hpp"

#include <algorithm>
#include <cmath>

#include "hexguide/ellipse_distance.hpp"

namespace hexguide {
namespace {

// Whether a point at (u, v) in the ellipse's frame is closer than `limit` to the ellipse (a, b)
// centred there on its axes.
bool closer_than(double u, double v, double a, double b, double limit) {
  if (limit <= 0.0) {
    // a robot already at or inside an obstacle: only the exact distance tells deeper from not
    return ellipse_distance(u, v, 0.0, 0.0, a, b, 0.0).distance < limit;
  }
  const double box_u = std::max(std::abs(u) - a, 0.0);
  const double box_v = std::max(std::abs(v) - b, 0.0);
  if (std::hypot(box_u, box_v) >= limit) {  // not squared: a tiny limit would underflow
    return false;                           // the ellipse lies inside its bounding box
  }
  const double scaled = std::hypot(u / a, v / b);
  if (scaled <= 1.0) {
    return true;  // inside
  }
  // the boundary point on the ray from the centre is no nearer than the nearest one
  if (std::hypot(u, v) * (1.0 - 1.0 / scaled) < limit) {
    return true;
  }
  return ellipse_distance(u, v, 0.0, 0.0, a, b, 0.0).distance < limit;
}

// The window's first and last cell index along one axis, clamped to [0, top] in floating point
// before the conversion (an obstacle 1e300 m away must not overflow it): empty when first > last.
std::int64_t first_cell(double lo, double spacing, std::int64_t top) {
  return static_cast<std::int64_t>(
      std::clamp(std::ceil(lo / spacing), 0.0, static_cast<double>(top + 1)));
}
std::int64_t last_cell(double hi, double spacing, std::int64_t top) {
  return static_cast<std::int64_t>(
      std::clamp(std::floor(hi / spacing), -1.0, static_cast<double>(top)));
}

}  // namespace

void detour_blocked_cells(const DetourGrid& grid, const double* ellipses, std::int64_t count,
                          double limit, std::uint8_t* blocked) {
  const std::int64_t side = 2 * grid.n + 1;
  const double ux = std::cos(grid.heading);
  const double uy = std::sin(grid.heading);
  for (std::int64_t k = 0; k < count; ++k) {
    const double* e = ellipses + 5 * k;
    const double cx = e[0], cy = e[1], a = e[2], b = e[3], theta = e[4];
    const double ct = std::cos(theta), st = std::sin(theta);
    // the ellipse's half extents along the push and across it (its support), grown by the
    // limit: the window of cells that can be blocked
    const double ru = std::hypot(a * (ct * ux + st * uy), b * (-st * ux + ct * uy));
    const double rv = std::hypot(a * (-ct * uy + st * ux), b * (st * uy + ct * ux));
    const double dx = cx - grid.x, dy = cy - grid.y;
    const double along = dx * ux + dy * uy;
    const double across = -dx * uy + dy * ux;
    if (!std::isfinite(along) || !std::isfinite(across)) {
      continue;  // so far away that the offset overflows: nowhere near the grid
    }
    const double reach_u = ru + std::max(limit, 0.0), reach_v = rv + std::max(limit, 0.0);
    const double s = grid.spacing, centre = static_cast<double>(grid.n) * s;
    const std::int64_t i0 = first_cell(along - reach_u, s, side - 1);
    const std::int64_t i1 = last_cell(along + reach_u, s, side - 1);
    const std::int64_t j0 = first_cell(across - reach_v + centre, s, side - 1);
    const std::int64_t j1 = last_cell(across + reach_v + centre, s, side - 1);
    for (std::int64_t j = j0; j <= j1; ++j) {
      const double off = static_cast<double>(j - grid.n) * s;
      for (std::int64_t i = i0; i <= i1; ++i) {
        std::uint8_t& cell = blocked[j * side + i];
        if (cell) {
          continue;
        }
        const double t = static_cast<double>(i) * s;
        const double px = grid.x + t * ux - off * uy;
        const double py = grid.y + t * uy + off * ux;
        const double rx = px - cx, ry = py - cy;
        if (closer_than(ct * rx + st * ry, -st * rx + ct * ry, a, b, limit)) {
          cell = 1;
        }
      }
    }
  }
}

}  // namespace hexguide
