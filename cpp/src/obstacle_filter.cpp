#include "hexguide/obstacle_filter.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "hexguide/bounding_ellipse.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kHalfPi = kPi / 2.0;
// Probabilities are floored so a model that the data ruled out can still come back, and the
// mixing weights never divide by zero.
constexpr double kMinProbability = 1e-9;

void require(bool ok, const std::string& message) {
  if (!ok) {
    throw std::invalid_argument(message);
  }
}

void require_non_negative(double value, const char* name) {
  require(std::isfinite(value) && value >= 0.0,
          std::string(name) + " must be finite and >= 0, got " + std::to_string(value));
}

void require_positive(double value, const char* name) {
  require(std::isfinite(value) && value > 0.0,
          std::string(name) + " must be finite and > 0, got " + std::to_string(value));
}

using Kinematics = Eigen::Matrix<double, 6, 1>;
using KinematicCovariance = Eigen::Matrix<double, 6, 6>;

// The kinematic components each model holds at zero.
void pin(MotionModel model, Kinematics& x, KinematicCovariance& P) {
  const int first = model == MotionModel::kStatic             ? 2
                    : model == MotionModel::kConstantVelocity ? 4
                                                              : 6;
  for (int i = first; i < 6; ++i) {
    x(i) = 0.0;
    P.row(i).setZero();
    P.col(i).setZero();
  }
}

// P <- A(dt) P A(dt)^T on the kinematic block by row and column operations: A is the identity
// plus a few entries, so dense products would be almost all multiplications by zero.
void propagate_covariance(KinematicCovariance& P, double dt) {
  const double h = 0.5 * dt * dt;
  for (int i = 0; i < 2; ++i) {
    P.row(i) += dt * P.row(2 + i) + h * P.row(4 + i);
    P.row(2 + i) += dt * P.row(4 + i);
  }
  for (int i = 0; i < 2; ++i) {
    P.col(i) += dt * P.col(2 + i) + h * P.col(4 + i);
    P.col(2 + i) += dt * P.col(4 + i);
  }
}

void propagate_state(Kinematics& x, double dt) {
  const double h = 0.5 * dt * dt;
  for (int i = 0; i < 2; ++i) {
    x(i) += dt * x(2 + i) + h * x(4 + i);
    x(2 + i) += dt * x(4 + i);
  }
}

// One model's time update of its (mixed) kinematics: pinned, propagated by eq. 32, its process
// noise added.
void predict_model(MotionModel model, double dt, const ObstacleFilterConfig& config, Kinematics& x,
                   KinematicCovariance& P) {
  pin(model, x, P);
  propagate_state(x, dt);
  propagate_covariance(P, dt);
  P += obstacle_process_noise(model, dt, config).topLeftCorner<6, 6>();
}

double wrap_near(double angle, double reference) {
  return angle - kPi * std::round((angle - reference) / kPi);
}

}  // namespace

void ObstacleFilterConfig::validate() const {
  require_positive(sigma_position, "sigma_position");
  require_positive(sigma_axis, "sigma_axis");
  require_positive(sigma_theta, "sigma_theta");
  require_non_negative(q_static, "q_static");
  require_non_negative(q_velocity, "q_velocity");
  require_non_negative(q_jerk, "q_jerk");
  require_non_negative(q_axis, "q_axis");
  require_non_negative(q_theta, "q_theta");
  require_positive(sigma_velocity0, "sigma_velocity0");
  require_positive(sigma_acceleration0, "sigma_acceleration0");
  double total = 0.0;
  for (double p : initial_probability) {
    require(std::isfinite(p) && p > 0.0, "initial_probability entries must be > 0");
    total += p;
  }
  require(std::abs(total - 1.0) < 1e-6, "initial_probability must sum to 1");
  for (double r : leave_rate) {
    require_non_negative(r, "leave_rate");
  }
  require(single_model >= -1 && single_model < kMotionModels,
          "single_model must be -1 (all models) or a MotionModel 0-2, got " +
              std::to_string(single_model));
  require_positive(min_axis, "min_axis");
}

void TrackLifecycleConfig::validate() const {
  require(confirm_hits >= 1, "confirm_hits must be >= 1, got " + std::to_string(confirm_hits));
  require_non_negative(tentative_timeout, "tentative_timeout");
  require_non_negative(coast_timeout, "coast_timeout");
}

ObstacleCovariance obstacle_transition(double dt) {
  ObstacleCovariance A = ObstacleCovariance::Identity();
  for (int i = 0; i < 2; ++i) {
    A(i, 2 + i) = dt;
    A(i, 4 + i) = 0.5 * dt * dt;
    A(2 + i, 4 + i) = dt;
  }
  return A;
}

ObstacleCovariance obstacle_process_noise(MotionModel model, double dt,
                                          const ObstacleFilterConfig& config) {
  ObstacleCovariance Q = ObstacleCovariance::Zero();
  const double t2 = dt * dt, t3 = t2 * dt, t4 = t3 * dt, t5 = t4 * dt;
  for (int i = 0; i < 2; ++i) {
    const int p = i, v = 2 + i, a = 4 + i;
    switch (model) {
      case MotionModel::kStatic:
        Q(p, p) = config.q_static * dt;
        break;
      case MotionModel::kConstantVelocity: {
        const double q = config.q_velocity;
        Q(p, p) = q * t3 / 3.0;
        Q(p, v) = Q(v, p) = q * t2 / 2.0;
        Q(v, v) = q * dt;
        break;
      }
      case MotionModel::kConstantAcceleration: {
        const double q = config.q_jerk;
        Q(p, p) = q * t5 / 20.0;
        Q(p, v) = Q(v, p) = q * t4 / 8.0;
        Q(p, a) = Q(a, p) = q * t3 / 6.0;
        Q(v, v) = q * t3 / 3.0;
        Q(v, a) = Q(a, v) = q * t2 / 2.0;
        Q(a, a) = q * dt;
        break;
      }
    }
  }
  Q(6, 6) = config.q_axis * dt;
  Q(7, 7) = config.q_axis * dt;
  Q(8, 8) = config.q_theta * dt;
  return Q;
}

double theta_variance(double a, double b, const ObstacleFilterConfig& config) {
  // Harmonic blend of (sigma_axis / |a - b|)^2 and (pi/2)^2: the angle error of a fit whose axes
  // differ by |a - b|, never more than a quarter turn.
  const double d2 = (a - b) * (a - b);
  const double s2 = config.sigma_axis * config.sigma_axis;
  const double cap = kHalfPi * kHalfPi;
  return config.sigma_theta * config.sigma_theta + s2 * cap / (d2 * cap + s2);
}

EllipseVector normalize_ellipse(const EllipseVector& ellipse) {
  EllipseVector out = ellipse;
  double theta = ellipse(4);
  if (out(2) < out(3)) {
    std::swap(out(2), out(3));
    theta += kHalfPi;
  }
  out(4) = wrap_half_turn(theta);
  return out;
}

EllipseVector align_ellipse(const EllipseVector& measured, double a_ref, double b_ref,
                            double theta_ref, const ObstacleFilterConfig& config) {
  const double s2 = config.sigma_axis * config.sigma_axis;
  const double t2 = theta_variance(a_ref, b_ref, config);
  auto cost = [&](double a, double b, double theta) {
    const double dt = theta - theta_ref;
    return ((a - a_ref) * (a - a_ref) + (b - b_ref) * (b - b_ref)) / s2 + dt * dt / t2;
  };
  const double same = wrap_near(measured(4), theta_ref);
  const double swapped = wrap_near(measured(4) + kHalfPi, theta_ref);
  EllipseVector out = measured;
  if (cost(measured(3), measured(2), swapped) < cost(measured(2), measured(3), same)) {
    out(2) = measured(3);
    out(3) = measured(2);
    out(4) = swapped;
  } else {
    out(4) = same;
  }
  return out;
}

ObstacleFilter::ObstacleFilter(const ObstacleFilterConfig& config, const EllipseVector& measurement)
    : config_(config) {
  require(measurement.allFinite(), "measurement must be finite");
  const EllipseVector z = normalize_ellipse(measurement);
  require(z(3) > 0.0, "measurement semi-axes must be > 0");
  Kinematics x = Kinematics::Zero();
  x(0) = z(0);
  x(1) = z(1);
  KinematicCovariance P = KinematicCovariance::Zero();
  const double sp2 = config.sigma_position * config.sigma_position;
  const double sv2 = config.sigma_velocity0 * config.sigma_velocity0;
  const double sa2 = config.sigma_acceleration0 * config.sigma_acceleration0;
  P.diagonal() << sp2, sp2, sv2, sv2, sa2, sa2;
  const int single = config.single_model;
  for (int j = 0; j < kMotionModels; ++j) {
    kin_[j] = x;
    kin_cov_[j] = P;
    // a single filter runs its model in every slot, so that any model's view is that filter
    pin(static_cast<MotionModel>(single < 0 ? j : single), kin_[j], kin_cov_[j]);
    probability_[j] = single < 0 ? config.initial_probability[j] : (j == single ? 1.0 : 0.0);
  }
  shape_ << z(2), z(3), z(4);
  const double sx2 = config.sigma_axis * config.sigma_axis;
  shape_cov_ = Eigen::Vector3d(sx2, sx2, theta_variance(z(2), z(3), config)).asDiagonal();
}

void ObstacleFilter::predict(double dt) {
  require(std::isfinite(dt) && dt >= 0.0, "dt must be finite and >= 0");
  if (dt == 0.0) {
    return;
  }
  shape_cov_(0, 0) += config_.q_axis * dt;
  shape_cov_(1, 1) += config_.q_axis * dt;
  shape_cov_(2, 2) += config_.q_theta * dt;
  if (config_.single_model >= 0) {
    Kinematics x = kin_[config_.single_model];
    KinematicCovariance P = kin_cov_[config_.single_model];
    predict_model(static_cast<MotionModel>(config_.single_model), dt, config_, x, P);
    kin_.fill(x);
    kin_cov_.fill(P);
    return;
  }
  // Markov switching over dt: model i is left with probability 1 - exp(-rate_i dt), the mass
  // split equally between the others.
  double Pi[kMotionModels][kMotionModels];
  for (int i = 0; i < kMotionModels; ++i) {
    const double leave = -std::expm1(-config_.leave_rate[i] * dt);
    for (int j = 0; j < kMotionModels; ++j) {
      Pi[i][j] = i == j ? 1.0 - leave : leave / (kMotionModels - 1);
    }
  }
  std::array<double, kMotionModels> predicted{};
  for (int j = 0; j < kMotionModels; ++j) {
    for (int i = 0; i < kMotionModels; ++i) {
      predicted[j] += Pi[i][j] * probability_[i];
    }
  }
  std::array<Kinematics, kMotionModels> mixed_x;
  std::array<KinematicCovariance, kMotionModels> mixed_P;
  for (int j = 0; j < kMotionModels; ++j) {
    Kinematics x = Kinematics::Zero();
    double w[kMotionModels];
    for (int i = 0; i < kMotionModels; ++i) {
      w[i] = Pi[i][j] * probability_[i] / predicted[j];
      x += w[i] * kin_[i];
    }
    KinematicCovariance P = KinematicCovariance::Zero();
    for (int i = 0; i < kMotionModels; ++i) {
      const Kinematics d = kin_[i] - x;
      P += w[i] * (kin_cov_[i] + d * d.transpose());
    }
    predict_model(static_cast<MotionModel>(j), dt, config_, x, P);
    mixed_x[j] = x;
    mixed_P[j] = P;
  }
  kin_ = mixed_x;
  kin_cov_ = mixed_P;
  probability_ = predicted;
}

void ObstacleFilter::update(const EllipseVector& measurement) {
  require(measurement.allFinite(), "measurement must be finite");
  require(measurement(2) > 0.0 && measurement(3) > 0.0, "measurement semi-axes must be > 0");
  const EllipseVector z = align_ellipse(measurement, shape_(0), shape_(1), shape_(2), config_);
  const double sp2 = config_.sigma_position * config_.sigma_position;
  const double sx2 = config_.sigma_axis * config_.sigma_axis;
  const Eigen::Matrix3d R_shape =
      Eigen::Vector3d(sx2, sx2, theta_variance(shape_(0), shape_(1), config_)).asDiagonal();

  // Joseph form (I - K H) P (I - K H)^T + K R K^T, which stays symmetric positive
  // semi-definite, evaluated as M = P - K (H P), then M - (M H^T - K R) K^T; H selects the
  // leading rows of each block, so H P and P H^T are picked out rather than multiplied.
  std::array<double, kMotionModels> log_likelihood{};
  const Eigen::Vector2d zp = z.head<2>();
  // a single filter updates its one model, the IMM each of them
  const int single = config_.single_model;
  const int first = single < 0 ? 0 : single;
  const int end = single < 0 ? kMotionModels : single + 1;
  for (int j = first; j < end; ++j) {
    Kinematics& x = kin_[j];
    KinematicCovariance& P = kin_cov_[j];
    const Eigen::Vector2d y = zp - x.head<2>();
    const Eigen::Matrix<double, 6, 2> PHt = P.leftCols<2>();
    const Eigen::Matrix2d S = P.topLeftCorner<2, 2>() + sp2 * Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d S_inv = S.inverse();
    const Eigen::Matrix<double, 6, 2> K = PHt * S_inv;
    x += K * y;
    const KinematicCovariance M = P - K * PHt.transpose();
    P = M - (M.leftCols<2>() - sp2 * K) * K.transpose();
    P = 0.5 * (P + P.transpose()).eval();
    // The models differ only in their kinematics, so they are weighed on the centre alone.
    log_likelihood[j] = -0.5 * (y.dot(S_inv * y) + std::log(S.determinant()));
  }
  {
    const Eigen::Vector3d y = z.tail<3>() - shape_;
    const Eigen::Matrix3d S = shape_cov_ + R_shape;
    const Eigen::Matrix3d K = shape_cov_ * S.inverse();
    shape_ += K * y;
    const Eigen::Matrix3d M = shape_cov_ - K * shape_cov_;
    shape_cov_ = M - (M - K * R_shape) * K.transpose();
    shape_cov_ = 0.5 * (shape_cov_ + shape_cov_.transpose()).eval();
  }
  if (single >= 0) {
    kin_.fill(kin_[single]);
    kin_cov_.fill(kin_cov_[single]);
    normalize_labels();
    return;
  }
  const double top = *std::max_element(log_likelihood.begin(), log_likelihood.end());
  double total = 0.0;
  for (int j = 0; j < kMotionModels; ++j) {
    probability_[j] *= std::exp(log_likelihood[j] - top);
    total += probability_[j];
  }
  double floored = 0.0;
  for (int j = 0; j < kMotionModels; ++j) {
    probability_[j] = std::max(probability_[j] / total, kMinProbability);
    floored += probability_[j];
  }
  for (double& p : probability_) {
    p /= floored;
  }
  normalize_labels();
}

void ObstacleFilter::normalize_labels() {
  // theta is defined modulo pi; keep it near (-pi/2, pi/2] so it never grows without bound.
  shape_(2) -= kPi * std::round(shape_(2) / kPi);
  shape_(0) = std::max(shape_(0), config_.min_axis);
  shape_(1) = std::max(shape_(1), config_.min_axis);
}

ObstacleState ObstacleFilter::model_state(MotionModel m) const {
  ObstacleState x;
  x << kin_[static_cast<int>(m)], shape_;
  return x;
}

ObstacleCovariance ObstacleFilter::model_covariance(MotionModel m) const {
  ObstacleCovariance P = ObstacleCovariance::Zero();
  P.topLeftCorner<6, 6>() = kin_cov_[static_cast<int>(m)];
  P.bottomRightCorner<3, 3>() = shape_cov_;
  return P;
}

ObstacleState ObstacleFilter::state() const {
  ObstacleState out;
  out << mixed_kinematics(), shape_;
  return out;
}

ObstacleCovariance ObstacleFilter::covariance() const {
  const Kinematics x = mixed_kinematics();
  ObstacleCovariance P = ObstacleCovariance::Zero();
  for (int j = 0; j < kMotionModels; ++j) {
    const Kinematics d = kin_[j] - x;
    P.topLeftCorner<6, 6>() += probability_[j] * (kin_cov_[j] + d * d.transpose());
  }
  P.bottomRightCorner<3, 3>() = shape_cov_;
  return P;
}

EllipseVector ObstacleFilter::ellipse() const {
  const Eigen::Vector2d c = mixed_kinematics().head<2>();
  EllipseVector e;
  e << c(0), c(1), std::max(shape_(0), config_.min_axis), std::max(shape_(1), config_.min_axis),
      shape_(2);
  return normalize_ellipse(e);
}

ObstacleFilter::Kinematics ObstacleFilter::mixed_kinematics() const {
  Kinematics x = Kinematics::Zero();
  for (int j = 0; j < kMotionModels; ++j) {
    x += probability_[j] * kin_[j];
  }
  return x;
}

namespace {

double largest_sigma(const Eigen::Matrix2d& S) {
  const double half_trace = 0.5 * (S(0, 0) + S(1, 1));
  const double half_diff = 0.5 * (S(0, 0) - S(1, 1));
  const double lambda = half_trace + std::sqrt(half_diff * half_diff + S(0, 1) * S(0, 1));
  return std::sqrt(std::max(lambda, 0.0));
}

}  // namespace

double ObstacleFilter::centre_sigma() const {
  const Eigen::Vector2d mean = mixed_kinematics().head<2>();
  const double sp2 = config_.sigma_position * config_.sigma_position;
  Eigen::Matrix2d S = sp2 * Eigen::Matrix2d::Identity();
  for (int j = 0; j < kMotionModels; ++j) {
    const Eigen::Vector2d d = kin_[j].head<2>() - mean;
    S += probability_[j] * (kin_cov_[j].topLeftCorner<2, 2>() + d * d.transpose());
  }
  return largest_sigma(S);
}

void ObstacleFilter::predict_horizon(int steps, double dt, double inflate_sigmas, double* out,
                                     double growth_sigmas) const {
  require(steps >= 0, "steps must be >= 0");
  require(std::isfinite(dt) && dt > 0.0, "dt must be finite and > 0");
  require(std::isfinite(inflate_sigmas) && inflate_sigmas >= 0.0,
          "inflate_sigmas must be finite and >= 0");
  require(std::isfinite(growth_sigmas) && growth_sigmas >= 0.0,
          "growth_sigmas must be finite and >= 0");
  const EllipseVector shape = ellipse();
  // Per model, the (p, v, a) blocks of one axis and the cross-axis block, gathered once.
  Eigen::Matrix3d Pxx[kMotionModels], Pxy[kMotionModels], Pyy[kMotionModels];
  Eigen::Vector3d kx[kMotionModels], ky[kMotionModels];
  for (int j = 0; j < kMotionModels; ++j) {
    const Kinematics& x = kin_[j];
    const KinematicCovariance& P = kin_cov_[j];
    kx[j] << x(0), x(2), x(4);
    ky[j] << x(1), x(3), x(5);
    for (int r = 0; r < 3; ++r) {
      for (int s = 0; s < 3; ++s) {
        Pxx[j](r, s) = P(2 * r, 2 * s);
        Pxy[j](r, s) = P(2 * r, 2 * s + 1);
        Pyy[j](r, s) = P(2 * r + 1, 2 * s + 1);
      }
    }
  }
  // Only what moves grows with the horizon: full growth once the static model is at most 0.1
  // likely, none from 0.5 up (a box settles near 0.9), linear in between so the ellipses never
  // jump when the probability crosses a threshold.
  const double moving = std::clamp((0.5 - probability_[0]) / 0.4, 0.0, 1.0);
  growth_sigmas *= moving;
  const bool spread = inflate_sigmas > 0.0 || growth_sigmas > 0.0;
  double variance_now = 0.0;
  for (int k = 0; k <= steps; ++k) {
    const double T = k * dt;
    // Row of A(T) acting on (p, v, a) of one axis; the transition is exact for any T, so the
    // horizon needs no step-by-step propagation.
    const Eigen::Vector3d c(1.0, T, 0.5 * T * T);
    // Position variance each model's process noise adds over T (the (0, 0) entries of Q(T)).
    const double q_position[kMotionModels] = {config_.q_static * T,
                                              config_.q_velocity * T * T * T / 3.0,
                                              config_.q_jerk * T * T * T * T * T / 20.0};
    Eigen::Vector2d mean_j[kMotionModels];
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int j = 0; j < kMotionModels; ++j) {
      mean_j[j] << c.dot(kx[j]), c.dot(ky[j]);
      mean += probability_[j] * mean_j[j];
    }
    double grow = 0.0;
    if (spread) {
      Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
      for (int j = 0; j < kMotionModels; ++j) {
        const Eigen::Vector2d d = mean_j[j] - mean;
        const double sxx = c.dot(Pxx[j] * c) + q_position[j];
        const double sxy = c.dot(Pxy[j] * c);
        const double syy = c.dot(Pyy[j] * c) + q_position[j];
        S(0, 0) += probability_[j] * (sxx + d(0) * d(0));
        S(0, 1) += probability_[j] * (sxy + d(0) * d(1));
        S(1, 1) += probability_[j] * (syy + d(1) * d(1));
      }
      S(1, 0) = S(0, 1);
      const double sigma = largest_sigma(S);
      if (k == 0) {
        variance_now = sigma * sigma;
      }
      // The uncertainty the prediction adds since the last frame: the step-0 ellipse is the
      // fitted one, which already holds the obstacle's cells.
      const double added = std::sqrt(std::max(sigma * sigma - variance_now, 0.0));
      grow = inflate_sigmas * sigma + growth_sigmas * added;
    }
    double* row = out + static_cast<std::ptrdiff_t>(k) * kEllipseDim;
    row[0] = mean(0);
    row[1] = mean(1);
    row[2] = shape(2) + grow;
    row[3] = shape(3) + grow;
    row[4] = shape(4);
  }
}

ObstacleTrackSet::ObstacleTrackSet(const ObstacleFilterConfig& filter,
                                   const TrackLifecycleConfig& lifecycle)
    : filter_config_(filter), lifecycle_(lifecycle) {
  filter_config_.validate();
  lifecycle_.validate();
}

void ObstacleTrackSet::advance(double t) {
  require(std::isfinite(t), "t must be finite");
  if (has_time_) {
    require(t > time_, "t must increase from frame to frame");
    const double dt = t - time_;
    for (auto& track : tracks_) {
      track.filter.predict(dt);
    }
  }
  time_ = t;
  has_time_ = true;
}

void ObstacleTrackSet::apply(const std::vector<int>& track_rows, const std::vector<int>& det_rows,
                             const double* detections, int m) {
  require(has_time_, "advance() must be called before apply()");
  require(track_rows.size() == det_rows.size(), "track_rows and det_rows must have equal length");
  require(m >= 0, "m must be >= 0");
  const int n = size();
  for (int d = 0; d < m; ++d) {
    const double* row = detections + static_cast<std::ptrdiff_t>(d) * kEllipseDim;
    for (int c = 0; c < kEllipseDim; ++c) {
      require(std::isfinite(row[c]), "detections must be finite");
    }
    require(row[2] > 0.0 && row[3] > 0.0, "detection semi-axes must be > 0");
  }
  std::vector<char> track_hit(n, 0), det_used(m, 0);
  for (std::size_t i = 0; i < track_rows.size(); ++i) {
    const int r = track_rows[i], d = det_rows[i];
    require(r >= 0 && r < n, "track row out of range");
    require(d >= 0 && d < m, "detection row out of range");
    require(!track_hit[r] && !det_used[d], "a track or detection is matched twice");
    track_hit[r] = 1;
    det_used[d] = 1;
  }
  auto detection = [&](int d) {
    return Eigen::Map<const EllipseVector>(detections +
                                           static_cast<std::ptrdiff_t>(d) * kEllipseDim);
  };
  for (std::size_t i = 0; i < track_rows.size(); ++i) {
    Track& track = tracks_[track_rows[i]];
    track.filter.update(detection(det_rows[i]));
    ++track.hits;
    track.last_hit = time_;
    if (track.status == TrackStatus::kCoasting ||
        (track.status == TrackStatus::kTentative && track.hits >= lifecycle_.confirm_hits)) {
      track.status = TrackStatus::kConfirmed;
    }
  }
  std::vector<Track> kept;
  kept.reserve(tracks_.size() + static_cast<std::size_t>(m));
  for (int r = 0; r < n; ++r) {
    Track& track = tracks_[r];
    if (!track_hit[r]) {
      const bool tentative = track.status == TrackStatus::kTentative;
      const double timeout = tentative ? lifecycle_.tentative_timeout : lifecycle_.coast_timeout;
      if (time_ - track.last_hit > timeout) {
        continue;
      }
      if (!tentative) {
        track.status = TrackStatus::kCoasting;
      }
    }
    kept.push_back(std::move(track));
  }
  for (int d = 0; d < m; ++d) {
    if (!det_used[d]) {
      const TrackStatus status =
          lifecycle_.confirm_hits <= 1 ? TrackStatus::kConfirmed : TrackStatus::kTentative;
      kept.push_back(
          Track{next_id_++, status, 1, time_, ObstacleFilter(filter_config_, detection(d))});
    }
  }
  tracks_ = std::move(kept);
}

void ObstacleTrackSet::gated_distances(const double* detections, int m, double d_max,
                                       double gate_sigmas, double outside, double* out) const {
  require(m >= 0, "m must be >= 0");
  require(d_max > 0.0 && gate_sigmas > 0.0, "d_max and gate_sigmas must be > 0");
  for (int i = 0; i < size(); ++i) {
    const ObstacleFilter& f = tracks_[i].filter;
    const ObstacleState x = f.state();
    const double gate = std::min(d_max, gate_sigmas * f.centre_sigma());
    double* row = out + static_cast<std::ptrdiff_t>(i) * m;
    for (int d = 0; d < m; ++d) {
      const double* det = detections + static_cast<std::ptrdiff_t>(d) * kEllipseDim;
      const double dist = std::hypot(det[0] - x(0), det[1] - x(1));
      row[d] = dist <= gate ? dist : outside;
    }
  }
}

void ObstacleTrackSet::clear() {
  tracks_.clear();
  has_time_ = false;
  time_ = 0.0;
}

void ObstacleTrackSet::erase(const std::vector<int>& rows) {
  std::vector<char> gone(tracks_.size(), 0);
  for (const int row : rows) {
    if (row < 0 || row >= size()) {
      throw std::invalid_argument("erase: track row out of range");
    }
    gone[static_cast<std::size_t>(row)] = 1;
  }
  std::size_t kept = 0;
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (gone[i] == 0) {
      if (kept != i) {
        tracks_[kept] = std::move(tracks_[i]);
      }
      ++kept;
    }
  }
  tracks_.erase(tracks_.begin() + static_cast<std::ptrdiff_t>(kept), tracks_.end());
}

std::vector<int> ObstacleTrackSet::reported(bool include_tentative) const {
  std::vector<int> rows;
  rows.reserve(tracks_.size());
  for (int i = 0; i < size(); ++i) {
    if (include_tentative || tracks_[i].status != TrackStatus::kTentative) {
      rows.push_back(i);
    }
  }
  return rows;
}

}  // namespace hexguide
