// A* on an occupancy grid for the global route: 8-connected, no corner cutting, the octile
// heuristic.
//
// Cells are row-major [iy, ix]. A move to an orthogonal neighbour costs 1, a diagonal one
// sqrt(2), and a diagonal move needs both orthogonal cells it passes between to be free, so the
// path never squeezes through a corner. The octile distance is consistent on that graph, so the
// first expansion of the goal gives a shortest path.
//
// Before searching, reachability is settled by labelling the free regions (diagonal moves add
// none without corner cutting, so they are 4-connected regions): an unreachable goal costs one
// sequential pass over the grid instead of an exhaustive search of the start's region.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace hexguide {

struct GridCell {
  std::int64_t iy = 0;
  std::int64_t ix = 0;
};

struct AstarResult {
  bool found = false;
  double cost = 0.0;            // path length in cells; meaningful only when found
  std::vector<GridCell> cells;  // start to goal inclusive; empty when not found
  std::int64_t expanded = 0;    // cells taken off the open list
};

// The largest grid the search accepts: it keeps 13 bytes per cell (cost, parent, state).
constexpr std::int64_t kAstarMaxCells = std::int64_t{1} << 28;

// `free_cells`: rows x cols bytes, contiguous row-major, non-zero for a free cell. Throws
// std::invalid_argument for sizes outside [1, kAstarMaxCells] cells, a null grid, start or goal
// outside the grid or on a blocked cell.
AstarResult astar_grid(const std::uint8_t* free_cells, std::int64_t rows, std::int64_t cols,
                       GridCell start, GridCell goal);

// The same shortest paths by jump point search (Harabor and Grastien's pruning, with the rules
// of moves that never cut a corner): A* over the cells where a shortest path may turn, reached
// by scanning straight and diagonal lines. Equal costs to astar_grid, usually far fewer
// expansions on maps with open areas; the path may be a different one of equal length.
AstarResult jump_point_search(const std::uint8_t* free_cells, std::int64_t rows, std::int64_t cols,
                              GridCell start, GridCell goal);

// True when `goal` can be reached from `start` (both free) under the same moves, by the run
// labelling described above. Exposed for the tests.
bool grid_connected(const std::uint8_t* free_cells, std::int64_t rows, std::int64_t cols,
                    GridCell start, GridCell goal);

}  // namespace hexguide
