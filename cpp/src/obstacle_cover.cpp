#include "hexguide/obstacle_cover.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>
#include <utility>

#include "hexguide/ellipse_distance.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Piece {
  std::int32_t cluster = 0;
  std::vector<std::int32_t> xy;  // interleaved (ix, iy)
  Ellipse ellipse;
  bool footprint = false;  // the ellipse reaches into the footprint disc
  bool whole = false;      // a short cluster: not split for area
  double excess = 0.0;     // area / (max_area_ratio * cell area); > 1 violates
  bool alive = true;
};

class Coverer {
 public:
  Coverer(double x0, double y0, double resolution, const CoverOptions& options)
      : x0_(x0), y0_(y0), res_(resolution), options_(options) {}

  void fit(Piece& piece) const {
    const std::size_t n = piece.xy.size() / 2;
    piece.ellipse = cells_ellipse(piece.xy.data(), n, x0_, y0_, res_);
    score(piece);
  }

  // The excess area and the footprint test of the piece's ellipse, for its cells.
  void score(Piece& piece) const {
    const std::size_t n = piece.xy.size() / 2;
    const double area = kPi * piece.ellipse.a * piece.ellipse.b;
    const double cell = std::max(res_, options_.min_cell);
    piece.excess =
        piece.whole ? 0.0 : area / (options_.max_area_ratio * static_cast<double>(n) * cell * cell);
    piece.footprint = false;
    if (options_.footprint_radius > 0.0) {
      const EllipseDistance d =
          ellipse_distance(options_.footprint_x, options_.footprint_y, piece.ellipse.cx,
                           piece.ellipse.cy, piece.ellipse.a, piece.ellipse.b, piece.ellipse.theta);
      // Into the disc, and nearer the robot than the piece's own cells by more than a cell:
      // only then does the ellipse cover free space the robot stands in (an L's inner corner).
      // One that comes no nearer than the obstacle's returns (a post or a person beside the
      // robot) stays whole, so the tracker keeps seeing one object where it matters most.
      piece.footprint =
          d.distance < options_.footprint_radius && d.distance < nearest_cell(piece) - res_;
    }
  }

  // Distance from the footprint's centre to the nearest point of the piece's cells.
  double nearest_cell(const Piece& piece) const {
    double best = std::numeric_limits<double>::infinity();
    const std::size_t n = piece.xy.size() / 2;
    for (std::size_t i = 0; i < n; ++i) {
      const double lo_x = x0_ + piece.xy[2 * i] * res_;
      const double lo_y = y0_ + piece.xy[2 * i + 1] * res_;
      const double dx =
          std::max({lo_x - options_.footprint_x, 0.0, options_.footprint_x - (lo_x + res_)});
      const double dy =
          std::max({lo_y - options_.footprint_y, 0.0, options_.footprint_y - (lo_y + res_)});
      best = std::min(best, std::hypot(dx, dy));
    }
    return best;
  }

  // Cuts the piece across the principal axis of its cell centres at their median.
  std::pair<Piece, Piece> split(const Piece& piece) const {
    const std::size_t n = piece.xy.size() / 2;
    double mx = 0.0;
    double my = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      mx += piece.xy[2 * i];
      my += piece.xy[2 * i + 1];
    }
    mx /= static_cast<double>(n);
    my /= static_cast<double>(n);
    double sxx = 0.0;
    double sxy = 0.0;
    double syy = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = piece.xy[2 * i] - mx;
      const double dy = piece.xy[2 * i + 1] - my;
      sxx += dx * dx;
      sxy += dx * dy;
      syy += dy * dy;
    }
    const double angle = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
    const double ux = std::cos(angle);
    const double uy = std::sin(angle);
    std::vector<std::pair<double, std::size_t>> order(n);
    for (std::size_t i = 0; i < n; ++i) {
      order[i] = {ux * piece.xy[2 * i] + uy * piece.xy[2 * i + 1], i};
    }
    const std::size_t half = n / 2;
    std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(half), order.end());
    Piece low;
    Piece high;
    low.cluster = high.cluster = piece.cluster;
    low.xy.reserve(2 * half);
    high.xy.reserve(2 * (n - half));
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k].second;
      Piece& side = k < half ? low : high;
      side.xy.push_back(piece.xy[2 * i]);
      side.xy.push_back(piece.xy[2 * i + 1]);
    }
    fit(low);
    fit(high);
    return {std::move(low), std::move(high)};
  }

 private:
  double x0_;
  double y0_;
  double res_;
  CoverOptions options_;
};

}  // namespace

std::vector<CoveredEllipse> cover_clusters(const std::int32_t* labels, std::ptrdiff_t rows,
                                           std::ptrdiff_t cols, const std::int32_t* cells,
                                           std::size_t n_cells, double x0, double y0,
                                           double resolution, const CoverOptions& options,
                                           CoverStats* stats) {
  if (!(options.max_area_ratio > 0.0) || !std::isfinite(options.max_area_ratio)) {
    throw std::invalid_argument("max_area_ratio must be finite and > 0");
  }
  if (!(options.min_cell >= 0.0) || !std::isfinite(options.min_cell)) {
    throw std::invalid_argument("min_cell must be finite and >= 0");
  }
  if (!(options.min_split_length >= 0.0) || !std::isfinite(options.min_split_length)) {
    throw std::invalid_argument("min_split_length must be finite and >= 0");
  }
  if (options.max_ellipses < 1) {
    throw std::invalid_argument("max_ellipses must be >= 1");
  }
  if (!(options.footprint_radius >= 0.0) || !std::isfinite(options.footprint_radius) ||
      !std::isfinite(options.footprint_x) || !std::isfinite(options.footprint_y)) {
    throw std::invalid_argument("the footprint must be finite with a radius >= 0");
  }
  if (!(resolution > 0.0) || !std::isfinite(resolution) || !std::isfinite(x0) ||
      !std::isfinite(y0)) {
    throw std::invalid_argument("the grid origin and resolution must be finite, resolution > 0");
  }
  if (rows < 0 || cols < 0 || (n_cells > 0 && (labels == nullptr || cells == nullptr))) {
    throw std::invalid_argument("labels and cells must describe a grid");
  }
  CoverStats local;
  CoverStats& st = stats != nullptr ? *stats : local;
  st = CoverStats{};
  const std::ptrdiff_t total = rows * cols;

  // Cells per cluster, in two passes over the listed cells.
  std::vector<std::int32_t> count;
  for (std::size_t i = 0; i < n_cells; ++i) {
    const std::int32_t cell = cells[i];
    if (cell < 0 || cell >= total) {
      throw std::invalid_argument("cells must be flat indices into the grid");
    }
    const std::int32_t label = labels[cell];
    if (label < 0) {
      continue;
    }
    if (static_cast<std::size_t>(label) >= count.size()) {
      count.resize(static_cast<std::size_t>(label) + 1, 0);
    }
    ++count[static_cast<std::size_t>(label)];
  }
  std::vector<Piece> pieces(count.size());
  for (std::size_t c = 0; c < count.size(); ++c) {
    pieces[c].cluster = static_cast<std::int32_t>(c);
    pieces[c].xy.reserve(2 * static_cast<std::size_t>(count[c]));
  }
  for (std::size_t i = 0; i < n_cells; ++i) {
    const std::int32_t cell = cells[i];
    const std::int32_t label = labels[cell];
    if (label < 0) {
      continue;
    }
    Piece& piece = pieces[static_cast<std::size_t>(label)];
    piece.xy.push_back(static_cast<std::int32_t>(cell % cols));
    piece.xy.push_back(static_cast<std::int32_t>(cell / cols));
  }
  // A cluster number without listed cells (not all cells were passed) has nothing to cover.
  pieces.erase(
      std::remove_if(pieces.begin(), pieces.end(), [](const Piece& p) { return p.xy.empty(); }),
      pieces.end());
  st.clusters = static_cast<std::int32_t>(pieces.size());

  const Coverer coverer(x0, y0, resolution, options);
  for (Piece& piece : pieces) {
    coverer.fit(piece);
    if (2.0 * std::max(piece.ellipse.a, piece.ellipse.b) <= options.min_split_length) {
      piece.whole = true;
      coverer.score(piece);  // the same cells: the same ellipse, only no longer split for area
    }
  }
  // Footprint pieces first (whatever the cap), then the largest excess area.
  auto priority = [](const Piece& p) {
    return p.footprint ? std::numeric_limits<double>::infinity() : p.excess;
  };
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry> queue;
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    queue.emplace(priority(pieces[i]), i);
  }
  auto alive = static_cast<std::int32_t>(pieces.size());
  while (!queue.empty()) {
    const auto [key, index] = queue.top();
    const bool footprint = pieces[index].footprint;
    if (!footprint && (key <= 1.0 || alive >= options.max_ellipses)) {
      break;
    }
    queue.pop();
    if (pieces[index].xy.size() < 4) {
      continue;  // a single cell: nothing left to split
    }
    auto halves = coverer.split(pieces[index]);
    pieces[index].alive = false;
    pieces[index].xy.clear();
    pieces[index].xy.shrink_to_fit();
    ++st.splits;
    st.footprint_splits += footprint ? 1 : 0;
    ++alive;
    for (Piece* half : {&halves.first, &halves.second}) {
      pieces.push_back(std::move(*half));
      queue.emplace(priority(pieces.back()), pieces.size() - 1);
    }
  }

  std::vector<const Piece*> kept;
  for (const Piece& p : pieces) {
    if (p.alive) {
      kept.push_back(&p);
    }
  }
  if (kept.size() > static_cast<std::size_t>(options.max_ellipses)) {
    // Keep the nearest: the planner needs the obstacles it may meet first.
    auto distance = [&](const Piece* p) {
      const Ellipse& e = p->ellipse;
      return ellipse_distance(options.footprint_x, options.footprint_y, e.cx, e.cy, e.a, e.b,
                              e.theta)
          .distance;
    };
    std::vector<std::pair<double, const Piece*>> ranked;
    ranked.reserve(kept.size());
    for (const Piece* p : kept) {
      ranked.emplace_back(distance(p), p);
    }
    std::stable_sort(ranked.begin(), ranked.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    st.dropped = static_cast<std::int32_t>(kept.size()) - options.max_ellipses;
    kept.clear();
    for (std::int32_t i = 0; i < options.max_ellipses; ++i) {
      kept.push_back(ranked[static_cast<std::size_t>(i)].second);
    }
  }
  st.cap_reached = alive >= options.max_ellipses;
  std::vector<CoveredEllipse> out;
  out.reserve(kept.size());
  for (const Piece* p : kept) {
    st.over_ratio += p->excess > 1.0 ? 1 : 0;  // 0 for a whole short cluster
    out.push_back({p->ellipse, p->cluster, static_cast<std::int32_t>(p->xy.size() / 2)});
  }
  // In the order of the clusters, and along each cluster in the order its pieces were made.
  std::stable_sort(out.begin(), out.end(), [](const CoveredEllipse& a, const CoveredEllipse& b) {
    return a.cluster < b.cluster;
  });
  return out;
}

}  // namespace hexguide
