// Kalman filtering of the ellipse obstacles of Section III.B(3): the 9-state model of the paper
// (x, y, vx, vy, ax, ay, a, b, theta) with the constant-acceleration transition of eq. 32, run as
// an interacting multiple model (IMM) of three motion hypotheses that share that transition:
// static (velocity and acceleration pinned to zero), constant velocity (acceleration pinned) and
// constant acceleration. The static hypothesis is what keeps a box still: its fitted ellipse
// wobbles, and a single kinematic filter turns that wobble into a drifting velocity.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace hexguide {

constexpr int kObstacleStateDim = 9;
constexpr int kEllipseDim = 5;
constexpr int kMotionModels = 3;

using ObstacleState = Eigen::Matrix<double, kObstacleStateDim, 1>;
using ObstacleCovariance = Eigen::Matrix<double, kObstacleStateDim, kObstacleStateDim>;
// (cx, cy, a, b, theta), the perception stage's ellipse and the filter's measurement.
using EllipseVector = Eigen::Matrix<double, kEllipseDim, 1>;

enum class MotionModel : int { kStatic = 0, kConstantVelocity = 1, kConstantAcceleration = 2 };

// Noise and model-switching parameters. Defaults suit pedestrians (0.5-3 m/s) and static
// obstacles seen at 10 Hz through minimum bounding ellipses of a 5 cm grid; docs/tracking.md
// explains each value. This is the only place they are written: hexguide.TrackerConfig reads
// its defaults of these fields through the bindings.
struct ObstacleFilterConfig {
  // Measurement standard deviations.
  double sigma_position = 0.05;  // m, ellipse centre
  double sigma_axis = 0.05;      // m, semi-axes
  double sigma_theta = 0.15;     // rad, orientation of a clearly elongated ellipse
  // Process noise spectral densities.
  double q_static = 1e-4;    // m^2/s, position random walk of a static obstacle
  double q_velocity = 0.05;  // m^2/s^3, white acceleration of the constant-velocity model
  double q_jerk = 1.0;       // m^2/s^5, white jerk of the constant-acceleration model
  double q_axis = 1e-3;      // m^2/s, random walk of each semi-axis
  double q_theta = 2.5e-2;   // rad^2/s, random walk of the orientation
  // Prior of a new track.
  double sigma_velocity0 = 1.5;      // m/s
  double sigma_acceleration0 = 1.0;  // m/s^2
  std::array<double, kMotionModels> initial_probability{{0.45, 0.45, 0.10}};
  // Rate (1/s) of leaving each model; the leaving mass goes equally to the other two. Rates, not
  // per-frame probabilities, so a late or dropped frame switches with the real elapsed time.
  std::array<double, kMotionModels> leave_rate{{0.5, 0.1, 0.5}};
  // -1: the three models interact (the IMM above). 0-2: that MotionModel alone, a single Kalman
  // filter whose probability stays 1, and initial_probability and leave_rate are not used; the
  // paper's filter is the constant-acceleration one of eq. 32 (2), kept for the ablation.
  int single_model = -1;
  // Semi-axes are kept at least this large (m) so a wild update can never flip an ellipse.
  double min_axis = 1e-3;

  // Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

// Transition of eq. 32 over `dt` seconds (the shape block is the identity).
ObstacleCovariance obstacle_transition(double dt);

// Discrete process noise of `model` over `dt`, exact for the continuous white-noise models, so
// Q(t1) propagated and added to Q(t2) equals Q(t1 + t2).
ObstacleCovariance obstacle_process_noise(MotionModel model, double dt,
                                          const ObstacleFilterConfig& config);

// Measurement variance of theta: sigma_theta^2 plus the ambiguity of a nearly round ellipse,
// whose orientation is undefined when a == b (bounded by (pi/2)^2).
double theta_variance(double a, double b, const ObstacleFilterConfig& config);

// The ellipse in the contract form: a >= b, theta in (-pi/2, pi/2].
EllipseVector normalize_ellipse(const EllipseVector& ellipse);

// Of the equivalent labellings (a, b, theta + k pi) and (b, a, theta + pi/2 + k pi) of the
// measured ellipse, the one nearest the reference shape (a_ref, b_ref, theta_ref).
EllipseVector align_ellipse(const EllipseVector& measured, double a_ref, double b_ref,
                            double theta_ref, const ObstacleFilterConfig& config);

// One obstacle: an IMM of the three motion models over the 9-state.
class ObstacleFilter {
 public:
  // Starts a track at the measured ellipse (any labelling; it is normalised).
  ObstacleFilter(const ObstacleFilterConfig& config, const EllipseVector& measurement);

  // Time update by dt >= 0 seconds (model mixing, then each model's prediction).
  void predict(double dt);
  // Measurement update with a finite ellipse (aligned to the track first).
  void update(const EllipseVector& measurement);

  // The moment-matched combination of the models.
  ObstacleState state() const;
  ObstacleCovariance covariance() const;
  const std::array<double, kMotionModels>& probabilities() const { return probability_; }
  // Model-conditioned state and covariance (the shape part is common to all models).
  ObstacleState model_state(MotionModel m) const;
  ObstacleCovariance model_covariance(MotionModel m) const;
  // Current ellipse estimate in the contract form.
  EllipseVector ellipse() const;
  // Standard deviation (m) of the next measured centre along its worst direction: the largest
  // principal value of the mixture's position covariance plus the measurement noise.
  double centre_sigma() const;

  // Writes steps + 1 ellipses (row-major (steps+1, 5)) at times 0, dt, ..., steps*dt ahead, each
  // the model mixture with the current probabilities held fixed over the horizon. Both semi-axes
  // grow by `inflate_sigmas` standard deviations sigma(T) of the predicted position along its
  // worst direction, plus `growth_sigmas` times sqrt(sigma(T)^2 - sigma(0)^2), the uncertainty
  // the prediction adds over the horizon, scaled by how likely the obstacle moves: fully when
  // the static model's probability is <= 0.1, not at all from 0.5 up, linearly in between. A
  // walker's ellipse widens with T; a static obstacle's stays the fitted one.
  void predict_horizon(int steps, double dt, double inflate_sigmas, double* out,
                       double growth_sigmas = 0.0) const;

 private:
  using Kinematics = Eigen::Matrix<double, 6, 1>;
  using KinematicCovariance = Eigen::Matrix<double, 6, 6>;
  using Shape = Eigen::Vector3d;

  void normalize_labels();
  // The probability-weighted mean of the models' kinematics.
  Kinematics mixed_kinematics() const;

  ObstacleFilterConfig config_;
  // The 9-state of each model is held as its kinematic part (x, y, vx, vy, ax, ay) and one
  // shape part (a, b, theta) shared by all models. This is exact, not an approximation: the
  // transition, noises and measurement never couple the two blocks, and the shape evolves the
  // same way under every model, so the models' shapes and shape covariances are identical and
  // mixing adds no cross terms. It makes a frame several times cheaper than 9x9 algebra.
  std::array<Kinematics, kMotionModels> kin_;
  std::array<KinematicCovariance, kMotionModels> kin_cov_;
  Shape shape_;
  Eigen::Matrix3d shape_cov_;
  std::array<double, kMotionModels> probability_;
};

enum class TrackStatus : int { kTentative = 0, kConfirmed = 1, kCoasting = 2 };

// Track lifecycle. A track is born tentative, confirmed after `confirm_hits` hits, coasts
// (predicted only) through misses and is deleted once no detection has matched it for longer
// than its timeout. As for ObstacleFilterConfig, hexguide.TrackerConfig reads these defaults.
struct TrackLifecycleConfig {
  int confirm_hits = 3;
  double tentative_timeout = 0.25;  // s without a hit before a tentative track is dropped
  double coast_timeout = 1.0;       // s without a hit before a confirmed track is dropped

  void validate() const;
};

// Every track of the scene in one container, so a frame is a handful of calls whatever the
// number of obstacles. Association is left to the caller (hexguide.ObstacleTracker runs the
// Hungarian matching); this class does the filtering and the bookkeeping.
class ObstacleTrackSet {
 public:
  ObstacleTrackSet(const ObstacleFilterConfig& filter, const TrackLifecycleConfig& lifecycle);

  // Moves every track to time t (> the current time once a frame has been seen).
  void advance(double t);
  // Applies the association of the frame at the current time: detection det_rows[i] updates
  // track track_rows[i]; every other track misses; every unmatched detection starts a track.
  // `detections` is row-major (m, 5). Then tracks past their timeout are deleted.
  void apply(const std::vector<int>& track_rows, const std::vector<int>& det_rows,
             const double* detections, int m);
  // Centre distances (eq. 30) from every track's predicted centre to every detection, row-major
  // (size(), m) into `out`; pairs outside the gate (eq. 31) -- further than d_max, or than
  // gate_sigmas standard deviations of the track's next measured centre -- get `outside`.
  void gated_distances(const double* detections, int m, double d_max, double gate_sigmas,
                       double outside, double* out) const;
  // Removes every track and forgets the time (ids keep counting).
  void clear();
  // Removes the tracks at `rows` (rows of the current order, any order, repeats allowed); the
  // others keep their order. Throws std::invalid_argument for a row out of range.
  void erase(const std::vector<int>& rows);

  int size() const { return static_cast<int>(tracks_.size()); }
  bool has_time() const { return has_time_; }
  double time() const { return time_; }
  std::int64_t next_id() const { return next_id_; }

  // Per-track views (index = row in the current track order).
  std::int64_t id(int i) const { return tracks_[i].id; }
  TrackStatus status(int i) const { return tracks_[i].status; }
  int hits(int i) const { return tracks_[i].hits; }
  double last_hit(int i) const { return tracks_[i].last_hit; }
  const ObstacleFilter& filter(int i) const { return tracks_[i].filter; }

  // Rows of the tracks to report: confirmed and coasting, plus tentative if asked.
  std::vector<int> reported(bool include_tentative) const;

 private:
  struct Track {
    std::int64_t id;
    TrackStatus status;
    int hits;
    double last_hit;
    ObstacleFilter filter;
  };

  ObstacleFilterConfig filter_config_;
  TrackLifecycleConfig lifecycle_;
  std::vector<Track> tracks_;
  std::int64_t next_id_ = 0;
  double time_ = 0.0;
  bool has_time_ = false;
};

}  // namespace hexguide
