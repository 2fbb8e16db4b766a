#include "hexguide/local_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "hexguide/bit_select.hpp"

namespace hexguide {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
// Scans that must see a cell as an obstacle before it is remembered: a walker's surface moves
// on within three scans (0.2 s: 0.3 m at 1.5 m/s), a static object's stays.
constexpr std::int32_t kConfirm = 3;
// Pairs of remembered and newest ground whose median re-levels the memory.
constexpr std::size_t kLevelSamples = 512;

void require(bool ok, const char* message) {
  if (!ok) {
    throw std::invalid_argument(message);
  }
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
}

double median(std::vector<float>& values) {
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

}  // namespace

void LocalMapConfig::validate() const {
  require(finite_positive(size), "size must be finite and > 0");
  require(finite_positive(resolution), "resolution must be finite and > 0");
  require(finite_positive(sensor_height), "sensor_height must be finite and > 0");
  require(finite_positive(step_height), "step_height must be finite and > 0");
  require(std::isfinite(tall_height) && tall_height >= step_height,
          "tall_height must be finite and >= step_height");
  require(std::isfinite(edge_reach) && edge_reach >= 0.0, "edge_reach must be finite and >= 0");
  require(std::isfinite(roughness) && roughness >= 0.0, "roughness must be finite and >= 0");
  require(std::isfinite(max_slope) && max_slope >= 0.0, "max_slope must be finite and >= 0");
  require(finite_positive(ground_cell), "ground_cell must be finite and > 0");
  require(ground_scans >= 0, "ground_scans must be >= 0");
  require(memory_scans >= 0, "memory_scans must be >= 0");
  require(free_scans >= 0, "free_scans must be >= 0");
  require(structure_scans >= 1, "structure_scans must be >= 1");
  require(std::isfinite(clear_margin) && clear_margin >= 0.0,
          "clear_margin must be finite and >= 0");
  require(std::isfinite(footprint_radius) && footprint_radius >= 0.0,
          "footprint_radius must be finite and >= 0");
  require(std::isfinite(edge_margin) && edge_margin >= 0.0, "edge_margin must be finite and >= 0");
  const double cells = std::round(size / resolution);
  require(cells >= 3.0 && cells <= 8192.0, "size / resolution must give 3..8192 cells a side");
}

LocalMap::LocalMap(const LocalMapConfig& config) : config_(config) {
  config_.validate();
  n_ = static_cast<Eigen::Index>(std::round(config_.size / config_.resolution));
  const auto cells = static_cast<std::size_t>(n_ * n_);
  zmax_.assign(cells, kNaN);
  zmin_.assign(cells, kNaN);
  height_.assign(cells, kNaN);
  binary_.assign(cells, 0);
  count_.assign(cells, 0);
  memory_at_.assign(cells, -1);
  coarse_ = std::max(1, static_cast<int>(std::lround(config_.ground_cell / config_.resolution)));
  inv_n_ = 1.0 / static_cast<double>(n_);
  // One more coarse cell than n / coarse: the coarse lattice is aligned with the world, not
  // with the window.
  nc_ = (n_ + coarse_ - 1) / coarse_ + 1;
  coarse_col_.resize(static_cast<std::size_t>(n_));
  coarse_row_.resize(static_cast<std::size_t>(n_));
  coarse_ground_.assign(static_cast<std::size_t>(nc_ * nc_), kInf);
  coarse_ground_cell_.assign(coarse_ground_.size(), 0);
  // A row stride coprime to the coarse rows, near 0.618 of them: the walk visits every row once.
  level_stride_ =
      std::max<Eigen::Index>(1, static_cast<Eigen::Index>(0.618 * static_cast<double>(nc_)));
  while (std::gcd(level_stride_, nc_) != 1) {
    ++level_stride_;
  }
  near_lowest_.assign(coarse_ground_.size(), kInf);
  scratch_.assign(coarse_ground_.size(), kInf);
  ground_.configure(nc_, config_.ground_scans);
  images_.resize(static_cast<std::size_t>(config_.free_scans) + 1);
  geometry_ = centered_grid(0.0, 0.0, config_.size, config_.resolution);
}

void LocalMap::near_lowest() {
  // The lowest return within edge_reach of every coarse cell (+inf where none): a separable
  // minimum over a square of (2 w + 1) cells. Cells never seen do not count: between the rings
  // of a sparse scan most cells are unknown, and a step is an edge only next to lower ground.
  const auto w =
      static_cast<Eigen::Index>(std::lround(config_.edge_reach / (config_.resolution * coarse_)));
  const Eigen::Index n = nc_;
  // Both passes as minima of shifted rows, so that every inner loop runs along memory.
  const float* lowest = reference_.lowest_data();
  for (Eigen::Index y = 0; y < n; ++y) {
    const float* in = lowest + y * n;
    float* out = near_lowest_.data() + y * n;
    std::copy(in, in + n, out);
    for (Eigen::Index d = 1; d <= w && d < n; ++d) {
      for (Eigen::Index x = d; x < n; ++x) {
        out[x] = std::min(out[x], in[x - d]);
      }
      for (Eigen::Index x = 0; x + d < n; ++x) {
        out[x] = std::min(out[x], in[x + d]);
      }
    }
  }
  // The vertical pass row by row, so that the inner loop runs along memory (vectorised).
  for (Eigen::Index y = 0; y < n; ++y) {
    float* out = scratch_.data() + y * n;
    const float* first = near_lowest_.data() + std::max<Eigen::Index>(0, y - w) * n;
    std::copy(first, first + n, out);
    for (Eigen::Index k = std::max<Eigen::Index>(0, y - w) + 1; k <= std::min(n - 1, y + w); ++k) {
      const float* in = near_lowest_.data() + k * n;
      for (Eigen::Index x = 0; x < n; ++x) {
        out[x] = std::min(out[x], in[x]);
      }
    }
  }
  near_lowest_.swap(scratch_);
}

bool LocalMap::walkable(double x, double y, double z) const {
  const double fx = (x - geometry_.origin_x) / config_.resolution;
  const double fy = (y - geometry_.origin_y) / config_.resolution;
  if (!(fx >= 0.0 && fx < static_cast<double>(n_) && fy >= 0.0 && fy < static_cast<double>(n_))) {
    return false;
  }
  const auto cell =
      static_cast<std::size_t>(static_cast<Eigen::Index>(fy) * n_ + static_cast<Eigen::Index>(fx));
  return zmax_[cell] - zmin_[cell] <= config_.step_height &&
         above_ground(x, y, z) <= config_.tall_height;
}

double LocalMap::above_ground(double x, double y, double z) const {
  const double fx = (x - geometry_.origin_x) / config_.resolution;
  const double fy = (y - geometry_.origin_y) / config_.resolution;
  if (!(fx >= 0.0 && fx < static_cast<double>(n_) && fy >= 0.0 && fy < static_cast<double>(n_))) {
    return 0.0;
  }
  const auto ix = static_cast<Eigen::Index>(fx);
  const auto iy = static_cast<Eigen::Index>(fy);
  return z - ground_at(static_cast<std::int32_t>(iy * n_ + ix), ix, iy);
}

void LocalMap::mark(double x, double y, float height, LocalMapStats& stats) {
  const double fx = (x - geometry_.origin_x) / config_.resolution;
  const double fy = (y - geometry_.origin_y) / config_.resolution;
  if (!(fx >= 0.0 && fx < static_cast<double>(n_) && fy >= 0.0 && fy < static_cast<double>(n_))) {
    return;
  }
  const auto ix = static_cast<Eigen::Index>(fx);
  const auto iy = static_cast<Eigen::Index>(fy);
  const auto cell = static_cast<std::int32_t>(iy * n_ + ix);
  if (binary_[cell] != 0 || !occupy(cell, ix, iy, stats)) {
    return;
  }
  if (std::isnan(height_[cell])) {
    touched_.push_back(cell);
    height_[cell] = height;
  } else {
    height_[cell] = std::max(height_[cell], height);
  }
  ++stats.ray_edge_cells;
}

void LocalMap::ray_edges(const float* xyz, LocalMapStats& stats) {
  // Pairs of neighbouring returns of the range image: consecutive rings of a column, and the
  // same ring in neighbouring columns, a nearer return N and a farther F. On ground no steeper
  // than max_slope and no rougher than `roughness`:
  //   - F stands no more than roughness + max_slope * (its extra reach) above N; a return
  //     that stands higher is a step up (a curb's face, however far the street's last ring);
  //   - the ray to F passed (nearly) over N, so it would have met the ground no later than
  //     where it comes down to the lowest such ground could be after N,
  //     z_N - roughness - max_slope (r - r_N); a return beyond that, and lower than N by more
  //     than a step, lies past a drop. So does one lower by a step when N itself stands more
  //     than the roughness above the reference (the lower envelope of max_slope cones on the
  //     returns, remembered ground included): no ground within the slope and the roughness
  //     reaches from there up to N. The ground ended between N and the point where the ray to
  //     F came down to N's height, and that stretch (a drop-off's lip and the shadow behind
  //     it, the far edge of a raised curb) is marked.
  // What ground may do is bounded by max_slope and roughness, so those bound the evidence; a
  // step_height in their place (0.07 m against 0.04 m) left the lips of 0.12-0.2 m drops 3.4-4.6 m
  // away and low curbs 5-5.5 m away unmarked.
  const RangeImage& image = images_[newest_image_];
  if (image.empty()) {
    return;
  }
  const RangeImageLayout& layout = image.layout();
  const int last_row = std::min(layout.elevation_bins - 1, image.row_of(0.05));
  const int cols = layout.azimuth_bins;
  const double sx = robot_x_;
  const double sy = robot_y_;
  const double h = config_.sensor_height;
  const double step = config_.step_height;
  const double slope = config_.max_slope;
  const double rough = config_.roughness;
  const double walk = 0.5 * config_.resolution;
  constexpr double kRangeNoise = 0.05;
  constexpr double kLongestLip = 1.5;
  struct Return {
    double x, y, z, r;
  };
  auto at = [&](std::int32_t i) {
    return Return{xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], image.range(i)};
  };
  auto compare = [&](const Return& a, const Return& b) {
    // Which of the two is nearer is as likely either way: indexed, not branched on.
    const Return* pair[2] = {&a, &b};
    const auto farther_first = static_cast<std::size_t>(!(a.r <= b.r));
    const Return& n = *pair[farther_first];
    const Return& f = *pair[1 - farther_first];
    if (!(f.r > n.r) || !(n.r > 0.0)) {
      return;
    }
    if (f.z - n.z > rough + slope * (f.r - n.r)) {
      mark(f.x, f.y, static_cast<float>(f.z - n.z), stats);
      return;
    }
    // N must lie on something walkable for the ground to have ended there: not on an upright
    // surface (a person's side, a post: the ray beside it is no evidence of a drop).
    if (!(n.z - f.z > step) || !(h > n.z) || !walkable(n.x, n.y, n.z)) {
      return;
    }
    const double descent = (h - f.z) / f.r;  // the ray's drop per metre
    const bool beyond =
        descent > slope && f.r > (h - n.z + rough - slope * n.r) / (descent - slope) + kRangeNoise;
    if (beyond || above_ground(n.x, n.y, n.z) > rough) {
      const double cross = std::min((h - n.z) / descent, n.r + kLongestLip);
      const double ux = (n.x - sx) / n.r;
      const double uy = (n.y - sy) / n.r;
      for (double d = n.r; d <= cross; d += walk) {
        mark(sx + d * ux, sy + d * uy, static_cast<float>(n.z - f.z), stats);
      }
    }
  };
  // Returns beyond edge_margin from the window are there for the free-space evidence only: the
  // edges are judged on the window's returns and those just beyond it, as if the rest had not
  // come back (a raised top's far edge is found by the last-return rule below, not by a ground
  // return 20 m away; nor is the shadow of a far curb marked).
  const double reach = 0.5 * config_.size + config_.edge_margin;
  auto within = [&](std::int32_t i) {
    return i >= 0 && std::fabs(xyz[3 * i] - sx) < reach && std::fabs(xyz[3 * i + 1] - sy) < reach;
  };
  // One sweep up the rows (the image is stored row by row); the last return seen in each
  // column is the ring below the current one.
  below_.assign(static_cast<std::size_t>(cols), -1);
  for (int row = 0; row <= last_row; ++row) {
    // Each bin is asked once whether it is within reach: as the neighbour of the bin before it,
    // and the answer kept for its own turn.
    const std::int32_t first = image.nearest(row, 0);
    const bool first_within = within(first);
    std::int32_t i = first;
    bool i_within = first_within;
    for (int col = 0; col < cols; ++col) {
      const bool wraps = col + 1 == cols;
      const std::int32_t beside = wraps ? first : image.nearest(row, col + 1);
      const bool beside_within = wraps ? first_within : within(beside);
      if (i_within) {
        const Return p = at(i);
        std::int32_t& below = below_[static_cast<std::size_t>(col)];
        if (below >= 0) {
          compare(at(below), p);
        }
        if (beside_within) {
          compare(p, at(beside));
        }
        below = i;
      }
      i = beside;
      i_within = beside_within;
    }
  }
  // The last return of a column has no F: the ray above it met nothing within the crop, which
  // reaches farther than any walkable ground behind a raised top would let the ray fly. On a
  // top standing more than the roughness above the reference (the far edge of a raised curb,
  // whose lower ground behind lies in its shadow) that is the same evidence as an F past the
  // drop.
  for (int col = 0; col < cols; ++col) {
    const std::int32_t last = below_[static_cast<std::size_t>(col)];
    if (last < 0) {
      continue;
    }
    const Return n = at(last);
    if (!(h > n.z) || !walkable(n.x, n.y, n.z)) {
      continue;
    }
    const double height = above_ground(n.x, n.y, n.z);
    if (height > rough) {
      mark(n.x, n.y, static_cast<float>(height), stats);
    }
  }
}

void LocalMap::reset() {
  clear_last();
  ground_.clear();
  memory_.clear();
  for (RangeImage& image : images_) {
    image.clear();
  }
  images_filled_ = 0;
}

void LocalMap::clear_last() {
  for (const std::int32_t cell : touched_) {
    zmax_[cell] = kNaN;
    zmin_[cell] = kNaN;
    height_[cell] = kNaN;
    count_[cell] = 0;
  }
  for (const std::int32_t cell : obstacles_) {
    binary_[cell] = 0;
  }
  for (const std::int32_t cell : marked_) {
    memory_at_[cell] = -1;
  }
  touched_.clear();
  obstacles_.clear();
  certain_.clear();
  structure_.clear();
  marked_.clear();
  newest_cells_ = 0;
}

double LocalMap::centre_x(Eigen::Index ix) const {
  return geometry_.origin_x + (static_cast<double>(ix) + 0.5) * config_.resolution;
}

double LocalMap::centre_y(Eigen::Index iy) const {
  return geometry_.origin_y + (static_cast<double>(iy) + 0.5) * config_.resolution;
}

bool LocalMap::occupy(std::int32_t cell, Eigen::Index ix, Eigen::Index iy, LocalMapStats& stats) {
  if (in_footprint(ix, iy)) {
    ++stats.footprint_cells;
    return false;
  }
  binary_[cell] = 1;
  obstacles_.push_back(cell);
  return true;
}

bool LocalMap::in_footprint(Eigen::Index ix, Eigen::Index iy) const {
  if (config_.footprint_radius <= 0.0) {
    return false;
  }
  // A cell whose circumcircle reaches the footprint could not be covered without an ellipse
  // reaching it too.
  const double reach = config_.footprint_radius + config_.resolution * std::sqrt(0.5);
  const double dx = centre_x(ix) - robot_x_;
  const double dy = centre_y(iy) - robot_y_;
  return dx * dx + dy * dy < reach * reach;
}

float LocalMap::ground_at(std::int32_t cell, Eigen::Index ix, Eigen::Index iy) const {
  const float coarse = reference_.at(coarse_col_[static_cast<std::size_t>(ix)],
                                     coarse_row_[static_cast<std::size_t>(iy)]);
  const float own = zmin_[cell];
  return own < coarse ? own : coarse;  // NaN (no return in the cell) compares false
}

void LocalMap::place_reference() {
  coarse_x0_ = floor_div(origin_ix_, coarse_);
  coarse_y0_ = floor_div(origin_iy_, coarse_);
  for (Eigen::Index i = 0; i < n_; ++i) {
    coarse_col_[static_cast<std::size_t>(i)] =
        static_cast<std::int32_t>(floor_div(origin_ix_ + i, coarse_) - coarse_x0_);
    coarse_row_[static_cast<std::size_t>(i)] =
        static_cast<std::int32_t>(floor_div(origin_iy_ + i, coarse_) - coarse_y0_);
  }
  reference_.reset(nc_, nc_, config_.resolution * coarse_);
}

LocalMapStats LocalMap::update(const float* xyz, std::size_t n, double robot_x, double robot_y) {
  require(n == 0 || xyz != nullptr, "points must not be null");
  require(std::isfinite(robot_x) && std::isfinite(robot_y), "the robot's position must be finite");
  LocalMapStats stats;
  clear_last();
  ++scan_;
  robot_x_ = robot_x;
  robot_y_ = robot_y;
  geometry_ = centered_grid(robot_x, robot_y, config_.size, config_.resolution);
  const double res = config_.resolution;
  origin_ix_ = std::llround(geometry_.origin_x / res);
  origin_iy_ = std::llround(geometry_.origin_y / res);
  place_reference();
  const double inv_res = 1.0 / res;
  const auto nd = static_cast<double>(n_);
  const double half = res * std::sqrt(0.5);
  const double sensor_z = config_.sensor_height;

  // The newest scan's free-space evidence.
  newest_image_ = (newest_image_ + 1) % images_.size();
  images_[newest_image_].build(xyz, n, robot_x, robot_y, sensor_z);
  images_filled_ = std::min(images_filled_ + 1, images_.size());

  // 1. The newest scan's highest and lowest return per cell: the cell of every return in a
  // vectorised pass over the range image's offsets from the sensor, then the scatter.
  cells_.resize(n);
  {
    const float* ex = images_[newest_image_].offsets_x();
    const float* ey = images_[newest_image_].offsets_y();
    const auto shift_x = static_cast<float>((robot_x - geometry_.origin_x) * inv_res);
    const auto shift_y = static_cast<float>((robot_y - geometry_.origin_y) * inv_res);
    const auto scale = static_cast<float>(inv_res);
    const auto side = static_cast<float>(n_);
    const auto stride = static_cast<std::int32_t>(n_);
    std::int32_t* __restrict out = cells_.data();
    // NaN fails every comparison; a non-finite z is dropped in the scatter below.
    for (std::size_t i = 0; i < n; ++i) {
      const float fx = shift_x + ex[i] * scale;
      const float fy = shift_y + ey[i] * scale;
      const bool inside = fx >= 0.0f && fx < side && fy >= 0.0f && fy < side;
      const std::int32_t cell =
          static_cast<std::int32_t>(fy) * stride + static_cast<std::int32_t>(fx);
      out[i] = inside ? cell : -1;
    }
  }
  {
    float* __restrict lo = zmin_.data();
    float* __restrict hi = zmax_.data();
    std::uint8_t* __restrict seen = count_.data();
    std::int32_t* cells = cells_.data();
    // Whether a return is its cell's first follows the rings, not a pattern a branch predictor
    // learns: the first return's values are masked in, and every return's cell is written to
    // the workspace, kept by advancing the count only for a first return. The workspace only
    // grows (only its first n_touched entries count), so no scan fills it.
    if (first_cells_.size() < n) {
      first_cells_.resize(n);
    }
    std::int32_t* __restrict touched = first_cells_.data();
    std::size_t n_touched = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::int32_t cell = cells[i];
      if (cell < 0) {
        continue;
      }
      const float z = xyz[3 * i + 2];
      if (!std::isfinite(z)) {
        cells[i] = -1;
        continue;
      }
      const std::uint8_t count = seen[cell];
      const auto first = static_cast<std::uint32_t>(count == 0);
      touched[n_touched] = cell;
      n_touched += first;
      // z replaces the cell's NaN (its first return) or a higher lowest and a lower highest
      // return through masks (std::min and std::max on floats are compiled into branches
      // here): the same values as those, bit for bit.
      const float low = lo[cell];
      const float high = hi[cell];
      lo[cell] = select_bits(select_mask((first != 0) | (z < low)), z, low);
      hi[cell] = select_bits(select_mask((first != 0) | (high < z)), z, high);
      seen[cell] = static_cast<std::uint8_t>(count + (count < 255 ? 1 : 0));
    }
    touched_.assign(touched, touched + n_touched);
  }
  newest_cells_ = touched_.size();
  for (std::size_t k = 0; k < newest_cells_; ++k) {
    const std::int32_t cell = touched_[k];
    Eigen::Index ix = 0;
    Eigen::Index iy = 0;
    locate(cell, ix, iy);
    reference_.add(coarse_col_[static_cast<std::size_t>(ix)],
                   coarse_row_[static_cast<std::size_t>(iy)], zmin_[cell]);
  }
  stats.known_cells = newest_cells_;

  // 2. The remembered ground joins the reference, re-levelled against the newest scan where
  // both have a return in the same fine cell (the newest cells' lowest returns include
  // obstacles; the median is the ground's shift). The fine cell, not the coarse one: the rings
  // move with the robot, so within a coarse cell the newest scan's returns lie systematically
  // further along the robot's way than the remembered ones, and on a slope the coarse cells'
  // differences read the slope over that shift as well; on a tilted plane of the scene suite
  // walked down they read a fifth to a half of the true shift, and the memory sank 3-4 cm in a
  // second.
  ground_.place(coarse_x0_, coarse_y0_, scan_);
  if (config_.ground_scans > 0) {
    // The first kLevelSamples pairs met row by row, the rows in a strided order that spreads
    // them over the whole window (in their own order they would all come from its first rows).
    std::vector<float>& differences = differences_;
    differences.clear();
    Eigen::Index cy = 0;
    for (Eigen::Index r = 0; r < nc_ && differences.size() < kLevelSamples; ++r) {
      for (Eigen::Index cx = 0; cx < nc_; ++cx) {
        const float known = ground_.at(cx, cy);
        if (!(known < kInf)) {
          continue;
        }
        const std::int64_t ix = ground_.fine_x(cx, cy) - origin_ix_;
        const std::int64_t iy = ground_.fine_y(cx, cy) - origin_iy_;
        if (ix < 0 || iy < 0 || ix >= n_ || iy >= n_) {
          continue;
        }
        const auto cell = static_cast<std::size_t>(iy * n_ + ix);
        if (count_[cell] != 0) {
          differences.push_back(zmin_[cell] - known);
        }
      }
      cy += level_stride_;
      cy = cy >= nc_ ? cy - nc_ : cy;
    }
    if (differences.size() >= 8) {
      const auto offset = static_cast<float>(std::clamp(median(differences), -0.2, 0.2));
      ground_.shift(offset);
      stats.ground_offset = offset;
    }
    for (Eigen::Index cy = 0; cy < nc_; ++cy) {
      for (Eigen::Index cx = 0; cx < nc_; ++cx) {
        const float known = ground_.at(cx, cy);
        if (known < kInf) {
          reference_.add(cx, cy, known);
          ++stats.ground_records;
        }
      }
    }
  }
  // The ground below the robot is z = 0 by definition.
  {
    const double fx = std::clamp((robot_x - geometry_.origin_x) * inv_res, 0.0, nd - 1.0);
    const double fy = std::clamp((robot_y - geometry_.origin_y) * inv_res, 0.0, nd - 1.0);
    reference_.add(coarse_col_[static_cast<std::size_t>(fx)],
                   coarse_row_[static_cast<std::size_t>(fy)], 0.0f);
  }
  reference_.solve(config_.max_slope);
  near_lowest();

  // 3. Heights above the ground and the obstacle cells; the rest of the newest scan's cells
  // are ground, remembered per coarse cell for the next scans.
  const auto step = static_cast<float>(config_.step_height);
  const auto tall = static_cast<float>(config_.tall_height);
  const bool keep_ground = config_.ground_scans > 0;
  for (std::size_t k = 0; k < newest_cells_; ++k) {
    const std::int32_t cell = touched_[k];
    const float zmin = zmin_[cell];
    const float zmax = zmax_[cell];
    Eigen::Index ix = 0;
    Eigen::Index iy = 0;
    locate(cell, ix, iy);
    const float h = zmax - ground_at(cell, ix, iy);
    height_[cell] = h;
    const auto coarse = static_cast<std::size_t>(coarse_row_[static_cast<std::size_t>(iy)] * nc_ +
                                                 coarse_col_[static_cast<std::size_t>(ix)]);
    const bool certain = zmax - zmin > step || h > tall;
    const bool obstacle = certain || (h > step && near_lowest_[coarse] < zmax - step);
    if (obstacle) {
      if (!occupy(cell, ix, iy, stats)) {
        continue;
      }
      if (certain) {
        certain_.push_back(cell);
      }
    } else if (keep_ground) {
      // The lowest ground return of the coarse cell (the first of equals) through a mask:
      // whether this one is lower follows no pattern.
      const float lowest = coarse_ground_[coarse];
      const std::uint32_t take = select_mask(zmin < lowest);
      coarse_ground_[coarse] = select_bits(take, zmin, lowest);
      coarse_ground_cell_[coarse] = select_bits(take, cell, coarse_ground_cell_[coarse]);
    }
  }
  if (keep_ground) {
    for (Eigen::Index cy = 0; cy < nc_; ++cy) {
      float* row = coarse_ground_.data() + cy * nc_;
      for (Eigen::Index cx = 0; cx < nc_; ++cx) {
        if (row[cx] < kInf) {
          Eigen::Index ix = 0;
          Eigen::Index iy = 0;
          locate(coarse_ground_cell_[static_cast<std::size_t>(cy * nc_ + cx)], ix, iy);
          ground_.observe(cx, cy, row[cx], static_cast<std::int32_t>(origin_ix_ + ix),
                          static_cast<std::int32_t>(origin_iy_ + iy));
          row[cx] = kInf;
        }
      }
    }
  }

  // Edges along the rays: consecutive returns of a column of the range image.
  ray_edges(xyz, stats);

  // 4. The memory of obstacle cells.
  if (config_.memory_scans > 0) {
    const RangeImage& newest = images_[newest_image_];
    const double bottom_lift = 0.25 * config_.step_height;
    // Rays crossing a column up to the sensor's height tell whether it stands (the range image
    // holds no higher rays). An overhang (a table top) is cleared by the rays beneath it and
    // found again in the scans that see it.
    const double column = config_.sensor_height;
    std::size_t kept = 0;
    for (std::size_t r = 0; r < memory_.size(); ++r) {
      const Remembered m = memory_[r];
      const std::int64_t ix = m.gx - origin_ix_;
      const std::int64_t iy = m.gy - origin_iy_;
      // A cell seen fewer than kConfirm times is only a candidate, dropped unless seen again
      // within free_scans.
      const std::int64_t limit =
          m.hits >= kConfirm ? config_.memory_scans : std::max(config_.free_scans, 1);
      if (ix < 0 || iy < 0 || ix >= n_ || iy >= n_ || scan_ - m.seen > limit) {
        continue;
      }
      const auto cell = static_cast<std::int32_t>(iy * n_ + ix);
      // A cell this scan sees as an obstacle stands; others are cleared when this scan sees
      // their ground (two returns or more in the cell, none higher than half the remembered
      // top), or when rays pass through them below that top. The rays are asked of half the
      // cells each scan, in turn: a cell is cleared within two scans at half the cost.
      const bool ask_rays = ((m.gx + m.gy + scan_) & 1) == 0;
      if (binary_[cell] == 0) {
        const double ground = ground_at(cell, ix, iy);
        if (count_[cell] >= 2 && zmax_[cell] < ground + 0.5 * m.height) {
          ++stats.cleared;
          continue;
        }
        if (ask_rays && newest.seen_through(centre_x(ix), centre_y(iy), half, ground + bottom_lift,
                                            ground + std::min<double>(m.height, column),
                                            config_.clear_margin)) {
          ++stats.cleared;
          continue;
        }
      }
      memory_[kept] = m;
      memory_at_[cell] = static_cast<std::int32_t>(kept);
      marked_.push_back(cell);
      ++kept;
    }
    memory_.resize(kept);
    // This scan's obstacle cells: refresh the remembered ones, remember the new ones unless an
    // earlier scan saw through them (they moved in).
    for (const std::int32_t cell : obstacles_) {
      Eigen::Index ix = 0;
      Eigen::Index iy = 0;
      locate(cell, ix, iy);
      const std::int32_t at = memory_at_[cell];
      if (at >= 0) {
        Remembered& m = memory_[at];
        m.height = height_[cell];
        m.hits += m.seen < scan_ ? 1 : 0;
        m.seen = scan_;
        continue;
      }
      const double ground = ground_at(cell, ix, iy);
      const double top = ground + std::min<double>(height_[cell], column);
      bool moving = false;
      for (std::size_t back = 1; back < images_filled_ && !moving; ++back) {
        const RangeImage& earlier =
            images_[(newest_image_ + images_.size() - back) % images_.size()];
        moving = earlier.seen_through(centre_x(ix), centre_y(iy), half, ground + bottom_lift, top,
                                      config_.clear_margin);
      }
      if (moving) {
        ++stats.refused_moving;
        continue;
      }
      memory_at_[cell] = static_cast<std::int32_t>(memory_.size());
      marked_.push_back(cell);
      memory_.push_back({static_cast<std::int32_t>(origin_ix_ + ix),
                         static_cast<std::int32_t>(origin_iy_ + iy), height_[cell], scan_, 1});
      ++stats.remembered_new;
    }
    // Remembered cells this scan did not see as obstacles are obstacles too.
    std::size_t remembered = 0;
    const std::int32_t structure_hits = std::max(kConfirm, config_.structure_scans);
    for (const Remembered& m : memory_) {
      if (m.hits < kConfirm) {
        continue;
      }
      ++remembered;
      const Eigen::Index ix = m.gx - origin_ix_;
      const Eigen::Index iy = m.gy - origin_iy_;
      const auto cell = static_cast<std::int32_t>(iy * n_ + ix);
      if (binary_[cell] == 0) {
        if (!occupy(cell, ix, iy, stats)) {
          continue;
        }
        if (std::isnan(height_[cell])) {
          height_[cell] = m.height;
          touched_.push_back(cell);
        }
      }
      if (m.hits >= structure_hits) {
        structure_.push_back(cell);
      }
    }
    stats.remembered = remembered;
    stats.structure_cells = structure_.size();
  }
  stats.obstacle_cells = obstacles_.size();
  return stats;
}

}  // namespace hexguide
