// The detour's grid (python/hexguide/planning/detour.py): which cells of a square grid laid along
// the user's push are too close to a static obstacle for the robot and the user behind it.
#pragma once

#include <cstdint>

namespace hexguide {

// The grid: (2 n + 1) x (2 n + 1) cells of `spacing` m, row j across the push (j = n on its
// line, j > n to its left), column i along it (i = 0 at the robot's position), so the centre of
// cell (j, i) is position + i spacing u + (j - n) spacing l, u = (cos heading, sin heading) and
// l = (-sin heading, cos heading).
struct DetourGrid {
  double x = 0.0;
  double y = 0.0;
  double heading = 0.0;
  double spacing = 0.1;
  std::int64_t n = 25;
};

// Marks blocked[j * (2 n + 1) + i] = 1 for every cell whose centre lies inside one of the
// `count` ellipses (cx, cy, a, b, theta, row-major) or closer than `limit` to it, and leaves the
// others as they were (the caller clears the grid). Only the cells within an ellipse's bounding
// box grown by `limit` are visited; bounds decide most of them (inside, or nearer than `limit`
// along the ray from the centre: blocked; `limit` beyond the bounding box: free) and the exact
// distance (ellipse_distance) decides the rest, so the result is exactly "signed distance <
// limit" at every cell centre.
void detour_blocked_cells(const DetourGrid& grid, const double* ellipses, std::int64_t count,
                          double limit, std::uint8_t* blocked);

}  // namespace hexguide
