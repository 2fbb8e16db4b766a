#include "hexguide/bounding_ellipse.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Final inflation of the axes so rounding in the caller's evaluation never puts a support point
// outside; far below any meaningful change of area.
constexpr double kSafety = 1e-12;

template <typename T>
using Point = std::array<T, 2>;

// Andrew's monotone chain on lexicographically sorted, distinct points; drops collinear points.
// Exact for integer coordinates.
template <typename T>
std::vector<Point<T>> convex_hull_of_sorted(const std::vector<Point<T>>& points) {
  using Wide = std::conditional_t<std::is_integral_v<T>, std::int64_t, double>;
  if (points.size() < 3) {
    return points;
  }
  auto cross = [](const Point<T>& o, const Point<T>& a, const Point<T>& b) {
    return (static_cast<Wide>(a[0]) - o[0]) * (static_cast<Wide>(b[1]) - o[1]) -
           (static_cast<Wide>(a[1]) - o[1]) * (static_cast<Wide>(b[0]) - o[0]);
  };
  std::vector<Point<T>> hull(2 * points.size());
  std::size_t k = 0;
  for (const auto& p : points) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) {
      --k;
    }
    hull[k++] = p;
  }
  const std::size_t lower = k + 1;
  for (std::size_t i = points.size() - 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) {
      --k;
    }
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

template <typename T>
std::vector<Point<T>> convex_hull(std::vector<Point<T>> points) {
  std::sort(points.begin(), points.end());
  points.erase(std::unique(points.begin(), points.end()), points.end());
  return convex_hull_of_sorted(points);
}

// Newton systems are small (the support is a handful of points); fixed capacity keeps them off
// the heap, and a larger support falls back to Khachiyan steps.
constexpr Eigen::Index kMaxNewton = 15;
using SmallMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxNewton + 1, kMaxNewton + 1>;
using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxNewton + 1, 1>;

Eigen::Matrix3d lifted_moment(const Eigen::Matrix<double, 3, Eigen::Dynamic>& z,
                              const Eigen::VectorXd& u) {
  Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < z.cols(); ++i) {
    if (u[i] > 0.0) {
      moment.noalias() += u[i] * z.col(i) * z.col(i).transpose();
    }
  }
  return moment;
}

// Minimum-area enclosing ellipse through its dual (Khachiyan's): with lifted points
// z_i = (x_i, y_i, 1), maximise log det(sum u_i z_i z_i^T) over weights u on the simplex. At the
// optimum z_i^T X^-1 z_i <= 3 for every point, with equality where u_i > 0. Plain Khachiyan
// (Frank-Wolfe) steps crawl on rasterised discs and slanted bars (thousands of iterations), so
// here they only bring in the most violated point, and equality-constrained Newton steps on the
// current support converge quadratically. Started from Kumar and Yildirim's extreme points, the
// support stays at a handful of points and each Newton system is tiny. `points` are the hull
// vertices, centred and scaled to unit size. The ellipse from the weights is finally scaled so
// that every point satisfies (p - c)^T A (p - c) <= 1 as evaluated here, whatever the iteration
// reached.
void solve_mvee(const std::vector<Eigen::Vector2d>& points, const EllipseOptions& options,
                Eigen::Vector2d* center, Eigen::Matrix2d* shape) {
  const auto m = static_cast<Eigen::Index>(points.size());
  constexpr double kLifted = 3.0;  // dimension + 1
  Eigen::Matrix<double, 3, Eigen::Dynamic> z(3, m);
  for (Eigen::Index i = 0; i < m; ++i) {
    z.col(i) << points[static_cast<std::size_t>(i)], 1.0;
  }
  Eigen::VectorXd u = Eigen::VectorXd::Zero(m);
  {
    // Extremes along x, then across the line joining them: three of them are affinely
    // independent for any non-collinear set, so the moment matrix starts invertible.
    Eigen::Index right = 0;
    Eigen::Index left = 0;
    z.row(0).maxCoeff(&right);
    z.row(0).minCoeff(&left);
    const Eigen::Vector2d along =
        points[static_cast<std::size_t>(right)] - points[static_cast<std::size_t>(left)];
    const Eigen::RowVectorXd across = Eigen::RowVector2d(-along.y(), along.x()) * z.topRows<2>();
    Eigen::Index up = 0;
    Eigen::Index down = 0;
    across.maxCoeff(&up);
    across.minCoeff(&down);
    for (const Eigen::Index i : {right, left, up, down}) {
      u[i] += 0.25;
    }
  }

  Eigen::VectorXd level(m);
  Eigen::VectorXd trial(m);
  std::vector<Eigen::Index> support;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const Eigen::Matrix3d moment = lifted_moment(z, u);
    const Eigen::Matrix3d inverse = moment.inverse();
    level = (inverse * z).cwiseProduct(z).colwise().sum().transpose();
    Eigen::Index worst = 0;
    const double highest = level.maxCoeff(&worst);
    support.clear();
    double spread = 0.0;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (u[i] > 0.0) {
        support.push_back(i);
        spread = std::max(spread, std::abs(level[i] - kLifted));
      }
    }
    const bool violated = highest > kLifted * (1.0 + options.tolerance);
    const bool settled = spread <= kLifted * options.tolerance;
    if (settled && !violated) {
      break;
    }
    // Polish the support with Newton while its own error dominates; once the support is
    // nearly optimal for itself, a violated point matters more and Khachiyan brings it in.
    // (Near the optimum, Newton's gain is below the rounding of log det, so polishing a settled
    // support against a far violator only stalls.)
    const double violation = highest / kLifted - 1.0;
    const bool polish = !settled && !(violated && spread <= 0.01 * kLifted * violation) &&
                        static_cast<Eigen::Index>(support.size()) < kMaxNewton;
    bool newton_taken = false;
    if (polish) {
      const auto n = static_cast<Eigen::Index>(support.size());
      Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxNewton> zs(3, n);
      SmallVector rhs = SmallVector::Zero(n + 1);
      for (Eigen::Index s = 0; s < n; ++s) {
        zs.col(s) = z.col(support[static_cast<std::size_t>(s)]);
        rhs[s] = level[support[static_cast<std::size_t>(s)]];
      }
      const SmallMatrix cross = zs.transpose() * inverse * zs;
      const SmallMatrix hessian = cross.cwiseProduct(cross);  // minus the objective's Hessian
      SmallVector direction;
      // Newton step on the simplex: hessian * d + nu * 1 = gradient, sum(d) = 0, solved through
      // the Schur complement. The Hessian is positive definite while the support has at most
      // six affinely generic points; otherwise (cocircular corners) it is singular along
      // directions in which the objective is flat, and the minimum-norm solution of the whole
      // system is taken instead.
      const Eigen::LDLT<SmallMatrix> ldlt(hessian);
      bool solved = false;
      // The pivots' spread is a cheap stand-in for the condition number here.
      const auto& pivots = ldlt.vectorD();
      if (ldlt.info() == Eigen::Success && pivots.minCoeff() > 1e-12 * pivots.maxCoeff()) {
        const SmallVector gradient = rhs.head(n);
        const SmallVector along = ldlt.solve(gradient);
        const SmallVector ones = ldlt.solve(SmallVector::Ones(n));
        const double weight = ones.sum();
        if (weight > 0.0) {
          direction = along - (along.sum() / weight) * ones;
          solved = direction.allFinite();
        }
      }
      if (!solved) {
        SmallMatrix kkt = SmallMatrix::Zero(n + 1, n + 1);
        kkt.topLeftCorner(n, n) = hessian;
        kkt.col(n).head(n).setOnes();
        kkt.row(n).head(n).setOnes();
        direction = Eigen::CompleteOrthogonalDecomposition<SmallMatrix>(kkt).solve(rhs).head(n);
      }
      double step = 1.0;
      Eigen::Index blocking = -1;
      for (Eigen::Index s = 0; s < n; ++s) {
        const double weight = u[support[static_cast<std::size_t>(s)]];
        if (direction[s] < 0.0 && weight < -direction[s] * step) {
          step = weight / -direction[s];
          blocking = s;
        }
      }
      const double current = std::log(moment.determinant());
      for (int halving = 0; halving < 20 && !newton_taken; ++halving) {
        trial = u;
        for (Eigen::Index s = 0; s < n; ++s) {
          trial[support[static_cast<std::size_t>(s)]] += step * direction[s];
        }
        if (blocking >= 0) {
          trial[support[static_cast<std::size_t>(blocking)]] = 0.0;
        }
        trial = trial.cwiseMax(0.0);
        trial /= trial.sum();
        const double det = lifted_moment(z, trial).determinant();
        // Gains near the optimum are below log det's rounding: accept a step that does not lose
        // more than that.
        if (det > 0.0 && std::log(det) >= current - 1e-13) {
          newton_taken = true;
        } else {
          step *= 0.5;
          blocking = -1;
        }
      }
      if (newton_taken) {
        u.swap(trial);
      }
    }
    if (!newton_taken) {
      if (violated) {
        // Khachiyan's step towards the most violated point, with its exact line search.
        const double step = (highest - kLifted) / (kLifted * (highest - 1.0));
        u *= 1.0 - step;
        u[worst] += step;
      } else {
        // Todd and Yildirim's away step: shift weight off the support point of lowest level.
        Eigen::Index low = support.front();
        for (const Eigen::Index i : support) {
          if (level[i] < level[low]) {
            low = i;
          }
        }
        const double ul = u[low];
        const double step =
            std::max((level[low] - kLifted) / (kLifted * (level[low] - 1.0)), -ul / (1.0 - ul));
        u *= 1.0 - step;
        u[low] = std::max(0.0, u[low] + step);
      }
    }
  }

  const Eigen::Matrix<double, 2, Eigen::Dynamic> p = z.topRows<2>();
  const Eigen::Vector2d c = p * u;
  const Eigen::Matrix2d scatter = p * u.asDiagonal() * p.transpose() - c * c.transpose();
  Eigen::Matrix2d a = scatter.inverse() / 2.0;
  double worst = 0.0;
  for (Eigen::Index i = 0; i < m; ++i) {
    const Eigen::Vector2d d = p.col(i) - c;
    worst = std::max(worst, d.dot(a * d));
  }
  a /= worst;
  *center = c;
  *shape = a;
}

// Ellipse of the shape matrix `shape` about `center` in coordinates scaled by `scale` and shifted
// by `offset`.
Ellipse to_ellipse(const Eigen::Vector2d& center, const Eigen::Matrix2d& shape,
                   const Eigen::Vector2d& offset, double scale) {
  const double p = shape(0, 0);
  const double q = 0.5 * (shape(0, 1) + shape(1, 0));
  const double r = shape(1, 1);
  const double mean = 0.5 * (p + r);
  const double radius = std::hypot(0.5 * (p - r), q);
  const double large = mean + radius;
  // Eigenvalue of the major axis, as det / large: mean - radius cancels for slender ellipses.
  const double small = (p * r - q * q) / large;
  if (!(small > 0.0) || !std::isfinite(large)) {
    throw std::invalid_argument("points are (nearly) collinear: the minimum ellipse degenerates");
  }
  Ellipse e;
  e.cx = offset.x() + scale * center.x();
  e.cy = offset.y() + scale * center.y();
  e.a = scale * (1.0 + kSafety) / std::sqrt(small);
  e.b = scale * (1.0 + kSafety) / std::sqrt(large);
  // The eigenvector of the larger eigenvalue is at atan2(2q, p - r) / 2; the major axis is
  // perpendicular to it. A circle has no axis: report 0.
  e.theta =
      radius <= 1e-14 * mean ? 0.0 : wrap_half_turn(0.5 * std::atan2(2.0 * q, p - r) + kPi / 2);
  if (e.b > e.a) {
    e.b = e.a;
  }
  return e;
}

// Ellipse of the hull vertices `hull` (at least three, not collinear), in the original frame.
Ellipse ellipse_of_hull(const std::vector<Eigen::Vector2d>& hull, const EllipseOptions& options) {
  Eigen::Vector2d low = hull.front();
  Eigen::Vector2d high = hull.front();
  for (const auto& h : hull) {
    low = low.cwiseMin(h);
    high = high.cwiseMax(h);
  }
  if (!(high - low).allFinite()) {
    throw std::invalid_argument("points span more than the largest double: the ellipse overflows");
  }
  // An axis-aligned rectangle (a single cell, a bar, a block of cells) is the affine image of a
  // square, whose minimum ellipse is its circumcircle: semi-axes w / sqrt(2) and h / sqrt(2).
  if (hull.size() == 4 && std::all_of(hull.begin(), hull.end(), [&](const Eigen::Vector2d& h) {
        return (h.x() == low.x() || h.x() == high.x()) && (h.y() == low.y() || h.y() == high.y());
      })) {
    const Eigen::Vector2d size = high - low;
    Ellipse e;
    e.cx = 0.5 * (low.x() + high.x());
    e.cy = 0.5 * (low.y() + high.y());
    e.a = (1.0 + kSafety) * size.maxCoeff() / std::sqrt(2.0);
    e.b = (1.0 + kSafety) * size.minCoeff() / std::sqrt(2.0);
    e.theta = size.y() > size.x() ? kPi / 2 : 0.0;
    if (e.b > 0.0) {
      return e;
    }
  }
  const Eigen::Vector2d offset = 0.5 * (low + high);
  const double scale = 0.5 * (high - low).maxCoeff();
  if (!(scale > 0.0)) {
    throw std::invalid_argument("points are (nearly) collinear: the minimum ellipse degenerates");
  }
  std::vector<Eigen::Vector2d> unit(hull.size());
  double area2 = 0.0;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    unit[i] = (hull[i] - offset) / scale;
  }
  for (std::size_t i = 0; i < unit.size(); ++i) {
    const Eigen::Vector2d& s = unit[i];
    const Eigen::Vector2d& t = unit[(i + 1) % unit.size()];
    area2 += s.x() * t.y() - s.y() * t.x();
  }
  // Twice the hull's area in the unit box (whose longer side is 2), i.e. 8x the fraction of the
  // bounding square it covers. Below this the hull is a sliver: the ellipse's axis ratio is
  // near 1e-6, where double precision can no longer place its minor axis. Any grid cluster is far
  // above it (a 1 x 10^5 bar of cells gives 8e-5).
  if (!(std::abs(area2) > 1e-6)) {
    throw std::invalid_argument(
        "points are (nearly) collinear: the minimum ellipse degenerates (axis ratio below ~1e-6)");
  }
  Eigen::Vector2d center;
  Eigen::Matrix2d shape;
  solve_mvee(unit, options, &center, &shape);
  Ellipse e = to_ellipse(center, shape, offset, scale);
  // Containment is exact for the shape matrix; for slender ellipses the conversion to axes and
  // angle can cost it a few ulps scaled by the axis ratio, so it is checked again in the form the
  // caller will use, and the axes widened if needed.
  double worst = 0.0;
  for (const auto& h : hull) {
    worst = std::max(worst, ellipse_level(e, h.x(), h.y()));
  }
  if (worst > 1.0) {
    const double widen = std::sqrt(worst) * (1.0 + kSafety);
    e.a *= widen;
    e.b *= widen;
  }
  if (!std::isfinite(e.a)) {
    throw std::invalid_argument("points span more than the largest double: the ellipse overflows");
  }
  return e;
}

void check_options(const EllipseOptions& options) {
  if (!(options.tolerance > 0.0) || !std::isfinite(options.tolerance)) {
    throw std::invalid_argument("tolerance must be a finite number > 0");
  }
  if (options.max_iterations < 1) {
    throw std::invalid_argument("max_iterations must be >= 1");
  }
}

// The ellipse of cell corners (row, col), fitted in cell units, where their hull is exact, then
// mapped to the world: rows start `row_offset` cells above the grid's origin (x0, y0).
Ellipse world_ellipse_of_corners(const std::vector<Point<std::int32_t>>& corners,
                                 const EllipseOptions& options, double x0, double y0,
                                 double resolution, double row_offset, const char* overflow) {
  const auto hull = convex_hull_of_sorted(corners);
  std::vector<Eigen::Vector2d> vertices;
  vertices.reserve(hull.size());
  for (const auto& h : hull) {
    vertices.emplace_back(static_cast<double>(h[1]), static_cast<double>(h[0]));
  }
  Ellipse e = ellipse_of_hull(vertices, options);
  e.cx = x0 + resolution * e.cx;
  e.cy = y0 + resolution * (e.cy + row_offset);
  e.a *= resolution;
  e.b *= resolution;
  if (!std::isfinite(e.cx) || !std::isfinite(e.cy) || !std::isfinite(e.a)) {
    throw std::invalid_argument(overflow);
  }
  return e;
}

}  // namespace

double wrap_half_turn(double angle) {
  // fmod is exact, and bounded in time for any finite angle; the result is in (-pi, pi).
  angle = std::fmod(angle, kPi);
  if (angle > kPi / 2) {
    angle -= kPi;
  } else if (angle <= -kPi / 2) {
    angle += kPi;
  }
  return angle;
}

double ellipse_level(const Ellipse& ellipse, double x, double y) {
  const double c = std::cos(ellipse.theta);
  const double s = std::sin(ellipse.theta);
  const double dx = x - ellipse.cx;
  const double dy = y - ellipse.cy;
  const double along = (c * dx + s * dy) / ellipse.a;
  const double across = (c * dy - s * dx) / ellipse.b;
  return along * along + across * across;
}

Ellipse min_bounding_ellipse(const double* xy, std::size_t n, const EllipseOptions& options) {
  check_options(options);
  if (n == 0) {
    throw std::invalid_argument("points must not be empty");
  }
  if (xy == nullptr) {
    throw std::invalid_argument("points must not be null");
  }
  std::vector<Point<double>> points(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = xy[2 * i];
    const double y = xy[2 * i + 1];
    if (!std::isfinite(x) || !std::isfinite(y)) {
      throw std::invalid_argument("points must be finite (no NaN or inf)");
    }
    points[i] = {x, y};
  }
  const auto hull = convex_hull(std::move(points));
  if (hull.size() < 3) {
    throw std::invalid_argument(
        "points are collinear or fewer than three: the minimum ellipse degenerates");
  }
  std::vector<Eigen::Vector2d> vertices;
  vertices.reserve(hull.size());
  for (const auto& h : hull) {
    vertices.emplace_back(h[0], h[1]);
  }
  return ellipse_of_hull(vertices, options);
}

Ellipse min_bounding_ellipse(const std::vector<Eigen::Vector2d>& points,
                             const EllipseOptions& options) {
  std::vector<double> xy(2 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    xy[2 * i] = points[i].x();
    xy[2 * i + 1] = points[i].y();
  }
  return min_bounding_ellipse(xy.data(), points.size(), options);
}

std::vector<Ellipse> cluster_ellipses(const std::int32_t* labels, std::ptrdiff_t rows,
                                      std::ptrdiff_t cols, double x0, double y0, double resolution,
                                      const EllipseOptions& options) {
  check_options(options);
  if (!(resolution > 0.0) || !std::isfinite(resolution)) {
    throw std::invalid_argument("resolution must be a finite number > 0");
  }
  if (!std::isfinite(x0) || !std::isfinite(y0)) {
    throw std::invalid_argument("origin must be finite");
  }
  if (rows < 0 || cols < 0) {
    throw std::invalid_argument("grid sizes must be non-negative");
  }
  constexpr std::ptrdiff_t kMaxSide = std::numeric_limits<std::int32_t>::max() / 4;
  if (rows > kMaxSide || cols > kMaxSide) {
    throw std::invalid_argument("grid side too large");
  }
  if (rows == 0 || cols == 0) {
    return {};
  }
  if (labels == nullptr) {
    throw std::invalid_argument("labels must not be null");
  }

  // Only the leftmost and rightmost cell of each cluster in each row can put corners on the
  // hull; everything between lies on the segment joining them. Per corner level (a horizontal
  // grid line) only the two extreme corners are kept, stored as (y, x) so that the rows'
  // raster order is already the lexicographic order the hull needs.
  struct RowExtent {
    std::int32_t row = -1;
    std::int32_t first = 0;
    std::int32_t last = 0;
  };
  const auto cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  std::vector<RowExtent> current;
  std::vector<std::vector<Point<std::int32_t>>> corners;
  auto flush = [&](std::size_t cluster) {
    const RowExtent& e = current[cluster];
    auto& out = corners[cluster];
    const std::int32_t left = e.first;
    const std::int32_t right = e.last + 1;
    if (!out.empty() && out.back()[0] == e.row) {
      Point<std::int32_t>& low = out[out.size() - 2];
      low[1] = std::min(low[1], left);
      out.back()[1] = std::max(out.back()[1], right);
    } else {
      out.push_back({e.row, left});
      out.push_back({e.row, right});
    }
    out.push_back({e.row + 1, left});
    out.push_back({e.row + 1, right});
  };
  for (std::ptrdiff_t y = 0; y < rows; ++y) {
    const std::int32_t* row = labels + y * cols;
    for (std::ptrdiff_t x = 0; x < cols; ++x) {
      // Most cells are free: skip eight at a time (-1 is all ones, so the AND is -1 only if all
      // eight are).
      while (x + 8 <= cols && (row[x] & row[x + 1] & row[x + 2] & row[x + 3] & row[x + 4] &
                               row[x + 5] & row[x + 6] & row[x + 7]) == -1) {
        x += 8;
      }
      if (x >= cols) {
        break;
      }
      const std::int32_t label = row[x];
      if (label < 0) {
        if (label < -1) {
          throw std::invalid_argument("labels must be -1 or a cluster number >= 0, got " +
                                      std::to_string(label));
        }
        continue;
      }
      const auto cluster = static_cast<std::size_t>(label);
      // Clusters 0..n-1 all have cells, so n cannot exceed the cell count; checking here also
      // keeps a stray huge label from sizing the per-cluster buffers.
      if (cluster >= cells) {
        throw std::invalid_argument("labels skip cluster numbers: label " + std::to_string(label) +
                                    " in a grid of " + std::to_string(cells) + " cells");
      }
      if (cluster >= current.size()) {
        current.resize(cluster + 1);
        corners.resize(cluster + 1);
      }
      RowExtent& e = current[cluster];
      if (e.row != y) {
        if (e.row >= 0) {
          flush(cluster);
        }
        e.row = static_cast<std::int32_t>(y);
        e.first = static_cast<std::int32_t>(x);
      }
      e.last = static_cast<std::int32_t>(x);
    }
  }
  std::vector<Ellipse> ellipses(current.size());
  for (std::size_t cluster = 0; cluster < current.size(); ++cluster) {
    if (current[cluster].row < 0) {
      throw std::invalid_argument("labels skip cluster number " + std::to_string(cluster) +
                                  ": clusters must be numbered 0..n-1");
    }
    flush(cluster);
    ellipses[cluster] = world_ellipse_of_corners(
        corners[cluster], options, x0, y0, resolution, 0.0,
        "origin and resolution put the cluster beyond the largest double: the ellipse overflows");
  }
  return ellipses;
}

Ellipse cells_ellipse(const std::int32_t* cells, std::size_t n, double x0, double y0,
                      double resolution, const EllipseOptions& options) {
  check_options(options);
  if (!(resolution > 0.0) || !std::isfinite(resolution)) {
    throw std::invalid_argument("resolution must be a finite number > 0");
  }
  if (n == 0 || cells == nullptr) {
    throw std::invalid_argument("cells must hold at least one cell");
  }
  // As for whole clusters: only each row's extreme cells can put corners on the hull.
  std::int32_t y_low = cells[1];
  std::int32_t y_high = cells[1];
  for (std::size_t i = 0; i < n; ++i) {
    y_low = std::min(y_low, cells[2 * i + 1]);
    y_high = std::max(y_high, cells[2 * i + 1]);
  }
  const auto span = static_cast<std::size_t>(static_cast<std::int64_t>(y_high) - y_low + 1);
  constexpr std::int32_t kEmpty = std::numeric_limits<std::int32_t>::max();
  std::vector<std::int32_t> first(span, kEmpty);
  std::vector<std::int32_t> last(span, std::numeric_limits<std::int32_t>::min());
  for (std::size_t i = 0; i < n; ++i) {
    const auto row = static_cast<std::size_t>(cells[2 * i + 1] - y_low);
    first[row] = std::min(first[row], cells[2 * i]);
    last[row] = std::max(last[row], cells[2 * i]);
  }
  // Corners as (y, x), relative to the lowest row so they stay small integers, in the
  // lexicographic order the hull needs; per grid line only the two extreme corners are kept.
  std::vector<Point<std::int32_t>> corners;
  corners.reserve(4 * span);
  for (std::size_t row = 0; row < span; ++row) {
    if (first[row] == kEmpty) {
      continue;
    }
    const auto y = static_cast<std::int32_t>(row);
    const std::int32_t left = first[row];
    const std::int32_t right = last[row] + 1;
    if (!corners.empty() && corners.back()[0] == y) {
      Point<std::int32_t>& low = corners[corners.size() - 2];
      low[1] = std::min(low[1], left);
      corners.back()[1] = std::max(corners.back()[1], right);
    } else {
      corners.push_back({y, left});
      corners.push_back({y, right});
    }
    corners.push_back({y + 1, left});
    corners.push_back({y + 1, right});
  }
  return world_ellipse_of_corners(corners, options, x0, y0, resolution, static_cast<double>(y_low),
                                  "the cells' ellipse overflows a double");
}

}  // namespace hexguide
