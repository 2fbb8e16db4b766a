#include "hexguide/route_astar.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

namespace hexguide {
namespace {

constexpr double kSqrt2 = 1.41421356237309504880;

struct Move {
  int dy;
  int dx;
  double cost;
};

// Orthogonal moves first: the diagonal test reads the two orthogonal cells anyway.
constexpr Move kMoves[8] = {{-1, 0, 1.0},     {1, 0, 1.0},     {0, -1, 1.0},    {0, 1, 1.0},
                            {-1, -1, kSqrt2}, {-1, 1, kSqrt2}, {1, -1, kSqrt2}, {1, 1, kSqrt2}};

std::string describe(GridCell c) {
  return "(" + std::to_string(c.iy) + ", " + std::to_string(c.ix) + ")";
}

void check_arguments(const std::uint8_t* free_cells, std::int64_t rows, std::int64_t cols,
                     GridCell start, GridCell goal) {
  if (rows < 1 || cols < 1 || rows > kAstarMaxCells / cols) {
    throw std::invalid_argument("free must have between 1 and " + std::to_string(kAstarMaxCells) +
                                " cells, got (" + std::to_string(rows) + ", " +
                                std::to_string(cols) + ")");
  }
  if (free_cells == nullptr) {
    throw std::invalid_argument("free must not be null");
  }
  const auto check = [&](GridCell c, const char* name) {
    if (c.iy < 0 || c.iy >= rows || c.ix < 0 || c.ix >= cols) {
      throw std::invalid_argument(std::string(name) + " " + describe(c) + " is outside the grid (" +
                                  std::to_string(rows) + ", " + std::to_string(cols) + ")");
    }
    if (free_cells[c.iy * cols + c.ix] == 0) {
      throw std::invalid_argument(std::string(name) + " " + describe(c) + " is not a free cell");
    }
  };
  check(start, "start");
  check(goal, "goal");
}

// Per-cell search state; the padded border is blocked.
constexpr std::uint8_t kBlocked = 0;
constexpr std::uint8_t kUnseen = 1;
constexpr std::uint8_t kOpen = 2;
constexpr std::uint8_t kClosed = 3;

struct Entry {
  double f;
  float h;  // tie-break only: among equal f the entry nearer the goal (the deeper one) first
  std::int32_t index;
};

// On open ground the tie-break makes the search run straight at the goal instead of widening
// over every tied cell.
inline bool later(const Entry& a, const Entry& b) { return a.f > b.f || (a.f == b.f && a.h > b.h); }

}  // namespace

bool grid_connected(const std::uint8_t* free_cells, std::int64_t rows, std::int64_t cols,
                    GridCell start, GridCell goal) {
  check_arguments(free_cells, rows, cols, start, goal);
  // A diagonal move needs both orthogonal cells free, so it never joins cells that two
  // orthogonal moves do not: reachability is 4-connectivity. Label it by runs of free cells,
  // row by row, with a union-find over the runs (sequential reads, no per-cell queue).
  struct Run {
    std::int64_t begin;
    std::int64_t end;  // exclusive
  };
  std::vector<Run> runs;
  std::vector<std::int64_t> row_start(static_cast<std::size_t>(rows) + 1, 0);
  for (std::int64_t iy = 0; iy < rows; ++iy) {
    row_start[static_cast<std::size_t>(iy)] = static_cast<std::int64_t>(runs.size());
    const std::uint8_t* row = free_cells + iy * cols;
    std::int64_t ix = 0;
    while (ix < cols) {
      while (ix < cols && row[ix] == 0) ++ix;
      if (ix == cols) break;
      const std::int64_t begin = ix;
      while (ix < cols && row[ix] != 0) ++ix;
      runs.push_back({begin, ix});
    }
  }
  row_start[static_cast<std::size_t>(rows)] = static_cast<std::int64_t>(runs.size());
  std::vector<std::int64_t> parent(runs.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<std::int64_t>(i);
  const auto find = [&](std::int64_t i) {
    while (parent[static_cast<std::size_t>(i)] != i) {
      const std::int64_t up = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
      parent[static_cast<std::size_t>(i)] = up;  // path halving
      i = up;
    }
    return i;
  };
  for (std::int64_t iy = 1; iy < rows; ++iy) {
    std::int64_t above = row_start[static_cast<std::size_t>(iy - 1)];
    const std::int64_t above_end = row_start[static_cast<std::size_t>(iy)];
    for (std::int64_t i = above_end; i < row_start[static_cast<std::size_t>(iy + 1)]; ++i) {
      const Run& run = runs[static_cast<std::size_t>(i)];
      while (above < above_end && runs[static_cast<std::size_t>(above)].end <= run.begin) ++above;
      for (std::int64_t j = above;
           j < above_end && runs[static_cast<std::size_t>(j)].begin < run.end; ++j) {
        const std::int64_t a = find(i);
        const std::int64_t b = find(j);
        if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
      }
    }
  }
  const auto run_of = [&](GridCell c) {
    std::int64_t i = row_start[static_cast<std::size_t>(c.iy)];
    while (runs[static_cast<std::size_t>(i)].end <= c.ix) ++i;
    return i;
  };
  return find(run_of(start)) == find(run_of(goal));
}

AstarResult astar_grid(const std::uint8_t* free_cells, std::int64_t rows, std::int64_t cols,
                       GridCell start, GridCell goal) {
  AstarResult result;
  if (!grid_connected(free_cells, rows, cols, start, goal)) return result;
  // The grid with a blocked border, so the neighbour loop needs no bounds checks.
  const std::int64_t pc = cols + 2;
  const std::int64_t pr = rows + 2;
  const auto n = static_cast<std::size_t>(pr * pc);
  std::vector<std::uint8_t> state(n, kBlocked);
  for (std::int64_t iy = 0; iy < rows; ++iy) {
    const std::uint8_t* row = free_cells + iy * cols;
    std::uint8_t* out = state.data() + (iy + 1) * pc + 1;
    for (std::int64_t ix = 0; ix < cols; ++ix) out[ix] = row[ix] != 0 ? kUnseen : kBlocked;
  }
  // Written before they are read (state says which are), so left uninitialised: only the pages
  // the search touches are ever paid for.
  std::unique_ptr<double[]> cost(new double[n]);
  std::unique_ptr<std::int32_t[]> parent(new std::int32_t[n]);
  const auto index = [pc](std::int64_t iy, std::int64_t ix) {
    return static_cast<std::int32_t>((iy + 1) * pc + ix + 1);
  };
  const std::int32_t s = index(start.iy, start.ix);
  const std::int32_t g = index(goal.iy, goal.ix);
  const auto gy = static_cast<std::int32_t>(goal.iy + 1);
  const auto gx = static_cast<std::int32_t>(goal.ix + 1);
  const auto stride = static_cast<std::int32_t>(pc);
  const std::int32_t offset[8] = {-stride,     stride,      -1,         1,
                                  -stride - 1, -stride + 1, stride - 1, stride + 1};
  // For a diagonal move, the two orthogonal cells it passes between.
  const std::int32_t side_a[4] = {-stride, -stride, stride, stride};
  const std::int32_t side_b[4] = {-1, 1, -1, 1};

  const auto heuristic = [gy, gx](std::int32_t iy, std::int32_t ix) {
    const double dy = std::abs(iy - gy);
    const double dx = std::abs(ix - gx);
    return (dx + dy) + (kSqrt2 - 2.0) * std::min(dx, dy);
  };
  cost[static_cast<std::size_t>(s)] = 0.0;
  parent[static_cast<std::size_t>(s)] = -1;
  state[static_cast<std::size_t>(s)] = kOpen;
  const double h0 = heuristic(gy - static_cast<std::int32_t>(goal.iy - start.iy),
                              gx - static_cast<std::int32_t>(goal.ix - start.ix));
  std::vector<Entry> open;
  open.reserve(4096);
  open.push_back({h0, static_cast<float>(h0), s});
  while (!open.empty()) {
    std::pop_heap(open.begin(), open.end(), later);
    const Entry top = open.back();
    open.pop_back();
    const auto here = static_cast<std::size_t>(top.index);
    if (state[here] == kClosed) continue;
    state[here] = kClosed;
    ++result.expanded;
    if (top.index == g) break;
    const double g_here = cost[here];
    const std::int32_t iy = top.index / stride;
    const std::int32_t ix = top.index % stride;
    for (int k = 0; k < 8; ++k) {
      const std::int32_t j = top.index + offset[k];
      const auto jj = static_cast<std::size_t>(j);
      const std::uint8_t seen = state[jj];
      if (seen == kBlocked || seen == kClosed) continue;
      if (k >= 4 && (state[static_cast<std::size_t>(top.index + side_a[k - 4])] == kBlocked ||
                     state[static_cast<std::size_t>(top.index + side_b[k - 4])] == kBlocked)) {
        continue;
      }
      const double candidate = g_here + kMoves[k].cost;
      if (seen == kUnseen || candidate < cost[jj]) {
        cost[jj] = candidate;
        parent[jj] = top.index;
        state[jj] = kOpen;
        const double h = heuristic(iy + kMoves[k].dy, ix + kMoves[k].dx);
        open.push_back({candidate + h, static_cast<float>(h), j});
        std::push_heap(open.begin(), open.end(), later);
      }
    }
  }
  const auto goal_index = static_cast<std::size_t>(g);
  if (state[goal_index] != kClosed) return result;  // the labelling said reachable: cannot happen
  result.found = true;
  result.cost = cost[goal_index];
  for (std::int32_t i = g; i != -1; i = parent[static_cast<std::size_t>(i)]) {
    result.cells.push_back({i / stride - 1, i % stride - 1});
  }
  std::reverse(result.cells.begin(), result.cells.end());
  return result;
}

namespace {

// Jump point search on the padded grid (1 = free, 0 = blocked, the border blocked): A* over
// the cells where an optimal path may turn, found by scanning along straight and diagonal
// lines. The rules are those of 8-connected moves without corner cutting: a diagonal step
// needs both orthogonal cells free, so only straight scans have forced neighbours, and a
// diagonal scan stops where one of its two straight scans finds a jump point.
class JumpPointSearch {
 public:
  JumpPointSearch(const std::uint8_t* walk, std::int32_t stride, std::int32_t goal)
      : walk_(walk), stride_(stride), goal_(goal) {}

  // The next jump point from `i` in direction (dx, dy), or -1.
  std::int32_t jump(std::int32_t i, int dx, int dy) const {
    if (dx != 0 && dy != 0) return jump_diagonal(i, dx, dy);
    return dx != 0 ? jump_straight(i, dx, stride_) : jump_straight(i, dy * stride_, 1);
  }

 private:
  bool free(std::int32_t i) const { return walk_[i] != 0; }

  // Along `step` (+-1 or +-stride); `side` is the perpendicular offset (stride or 1).
  std::int32_t jump_straight(std::int32_t i, std::int32_t step, std::int32_t side) const {
    while (true) {
      i += step;
      if (!free(i)) return -1;
      if (i == goal_) return i;
      // a free cell beside us whose way in from behind is blocked: only through here
      if ((free(i + side) && !free(i - step + side)) ||
          (free(i - side) && !free(i - step - side))) {
        return i;
      }
    }
  }

  std::int32_t jump_diagonal(std::int32_t i, int dx, int dy) const {
    const std::int32_t step_y = dy * stride_;
    while (true) {
      i += step_y + dx;
      if (!free(i)) return -1;
      if (i == goal_) return i;
      if (jump_straight(i, dx, stride_) != -1 || jump_straight(i, step_y, 1) != -1) return i;
      if (!(free(i + dx) && free(i + step_y))) return -1;  // the next step would cut a corner
    }
  }

  const std::uint8_t* walk_;
  std::int32_t stride_;
  std::int32_t goal_;
};

int sign(std::int32_t v) { return (v > 0) - (v < 0); }

}  // namespace

AstarResult jump_point_search(const std::uint8_t* free_cells, std::int64_t rows, std::int64_t cols,
                              GridCell start, GridCell goal) {
  AstarResult result;
  if (!grid_connected(free_cells, rows, cols, start, goal)) return result;
  const std::int64_t pc = cols + 2;
  const auto n = static_cast<std::size_t>((rows + 2) * pc);
  std::vector<std::uint8_t> walk(n, 0);
  for (std::int64_t iy = 0; iy < rows; ++iy) {
    const std::uint8_t* row = free_cells + iy * cols;
    std::uint8_t* out = walk.data() + (iy + 1) * pc + 1;
    for (std::int64_t ix = 0; ix < cols; ++ix) out[ix] = row[ix] != 0 ? 1 : 0;
  }
  const auto stride = static_cast<std::int32_t>(pc);
  const auto index = [pc](std::int64_t iy, std::int64_t ix) {
    return static_cast<std::int32_t>((iy + 1) * pc + ix + 1);
  };
  const std::int32_t s = index(start.iy, start.ix);
  const std::int32_t g = index(goal.iy, goal.ix);
  const JumpPointSearch jps(walk.data(), stride, g);
  // Only jump points are ever touched: state says which entries of cost and parent are set.
  std::vector<std::uint8_t> state(n, kUnseen);
  std::unique_ptr<double[]> cost(new double[n]);
  std::unique_ptr<std::int32_t[]> parent(new std::int32_t[n]);
  const auto gy = static_cast<std::int32_t>(goal.iy + 1);
  const auto gx = static_cast<std::int32_t>(goal.ix + 1);
  const auto octile = [](std::int32_t dy, std::int32_t dx) {
    const double ady = std::abs(dy);
    const double adx = std::abs(dx);
    return (adx + ady) + (kSqrt2 - 2.0) * std::min(adx, ady);
  };
  const auto heuristic = [&](std::int32_t i) { return octile(i / stride - gy, i % stride - gx); };
  const auto free = [&](std::int32_t i) { return walk[static_cast<std::size_t>(i)] != 0; };
  cost[static_cast<std::size_t>(s)] = 0.0;
  parent[static_cast<std::size_t>(s)] = -1;
  state[static_cast<std::size_t>(s)] = kOpen;
  std::vector<Entry> open;
  open.reserve(1024);
  const double h0 = heuristic(s);
  open.push_back({h0, static_cast<float>(h0), s});
  int dirs[8][2];
  while (!open.empty()) {
    std::pop_heap(open.begin(), open.end(), later);
    const Entry top = open.back();
    open.pop_back();
    const auto here = static_cast<std::size_t>(top.index);
    if (state[here] == kClosed) continue;
    state[here] = kClosed;
    ++result.expanded;
    if (top.index == g) break;
    const std::int32_t i = top.index;
    const std::int32_t iy = i / stride;
    const std::int32_t ix = i % stride;
    // The directions worth scanning from i: all moves at the start, else the natural ones of
    // the arrival direction and, after a straight arrival, the forced sides.
    int count = 0;
    const std::int32_t p = parent[here];
    if (p < 0) {
      for (const Move& m : kMoves) {
        if (m.dx != 0 && m.dy != 0 && !(free(i + m.dx) && free(i + m.dy * stride))) continue;
        dirs[count][0] = m.dx;
        dirs[count][1] = m.dy;
        ++count;
      }
    } else {
      const int dx = sign(ix - p % stride);
      const int dy = sign(iy - p / stride);
      const auto add = [&](int ddx, int ddy) {
        dirs[count][0] = ddx;
        dirs[count][1] = ddy;
        ++count;
      };
      if (dx != 0 && dy != 0) {
        const bool along_x = free(i + dx);
        const bool along_y = free(i + dy * stride);
        if (along_x) add(dx, 0);
        if (along_y) add(0, dy);
        if (along_x && along_y) add(dx, dy);
      } else if (dx != 0) {
        const bool ahead = free(i + dx);
        if (ahead) add(dx, 0);
        for (int side : {1, -1}) {
          // only a forced side: the cell beside us whose way in from behind is blocked
          if (!free(i + side * stride) || free(i - dx + side * stride)) continue;
          add(0, side);
          if (ahead) add(dx, side);
        }
      } else {
        const bool ahead = free(i + dy * stride);
        if (ahead) add(0, dy);
        for (int side : {1, -1}) {
          if (!free(i + side) || free(i - dy * stride + side)) continue;
          add(side, 0);
          if (ahead) add(side, dy);
        }
      }
    }
    const double g_here = cost[here];
    for (int k = 0; k < count; ++k) {
      const std::int32_t j = jps.jump(i, dirs[k][0], dirs[k][1]);
      if (j < 0) continue;
      const auto jj = static_cast<std::size_t>(j);
      if (state[jj] == kClosed) continue;
      // along one direction: k straight steps, or k diagonal ones
      const std::int32_t steps = std::max(std::abs(j / stride - iy), std::abs(j % stride - ix));
      const double candidate = g_here + steps * (dirs[k][0] != 0 && dirs[k][1] != 0 ? kSqrt2 : 1.0);
      if (state[jj] == kUnseen || candidate < cost[jj]) {
        cost[jj] = candidate;
        parent[jj] = i;
        state[jj] = kOpen;
        const double h = heuristic(j);
        open.push_back({candidate + h, static_cast<float>(h), j});
        std::push_heap(open.begin(), open.end(), later);
      }
    }
  }
  const auto goal_index = static_cast<std::size_t>(g);
  if (state[goal_index] != kClosed) return result;
  result.found = true;
  result.cost = cost[goal_index];
  // Jump points back to the start, each segment filled in cell by cell.
  std::vector<std::int32_t> points;
  for (std::int32_t i = g; i != -1; i = parent[static_cast<std::size_t>(i)]) points.push_back(i);
  std::reverse(points.begin(), points.end());
  result.cells.push_back({points[0] / stride - 1, points[0] % stride - 1});
  for (std::size_t k = 1; k < points.size(); ++k) {
    std::int32_t y = points[k - 1] / stride;
    std::int32_t x = points[k - 1] % stride;
    const std::int32_t ty = points[k] / stride;
    const std::int32_t tx = points[k] % stride;
    const int dy = sign(ty - y);
    const int dx = sign(tx - x);
    while (y != ty || x != tx) {
      y += dy;
      x += dx;
      result.cells.push_back({y - 1, x - 1});
    }
  }
  return result;
}

}  // namespace hexguide
