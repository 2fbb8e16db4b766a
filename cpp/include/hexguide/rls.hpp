// Recursive least squares with exponential forgetting and a measurement weight, the wrench
// estimator of the guide robot (paper eqs. 5-9, as mended in docs/design.md).
//
// After samples (H_1, y_1) .. (H_N, y_N) the estimate minimises
//   sum_n alpha^(N-n) ||y_n - H_n x||^2_D + alpha^N ||x - x_0||^2_(P_0^-1),
// and P_N is the inverse of that cost's Hessian / 2. Each update is the covariance form
//   S = alpha D^-1 + H P H^T,  K = P H^T S^-1,  x += K (y - H x),  P = (P - K S K^T) / alpha,
// evaluated through the Cholesky factor S = L L^T: with G = P H^T L^-T, K S K^T = G G^T and
// K e = G (L^-1 e), so K itself is never formed and the downdate of P is a symmetric rank-m
// product of which only one triangle is computed.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace hexguide {

class RlsEstimator {
 public:
  using Matrix = Eigen::MatrixXd;
  using Vector = Eigen::VectorXd;

  // The largest number of unknowns, and of measurements per sample. The filter keeps several
  // dim x dim matrices (P_0, P, the downdate) and an m x m innovation matrix, and each update
  // costs O(dim^2 m + m^3): at the limit that is some 100 MB and seconds per update, far beyond
  // the hexapod's 24. Larger sizes are refused before anything is allocated.
  static constexpr int kMaxDim = 2000;

  // `dim` unknowns; `forgetting` alpha in (0, 1]. `weight` D (m x m, symmetric positive
  // definite) fixes the measurement size m; an empty matrix means D = I for whatever m each
  // sample has. `initial` x_0 (empty: zeros); `initial_covariance` P_0 (dim x dim SPD; empty:
  // the identity). Throws std::invalid_argument on any invalid argument, among them dim or m
  // above kMaxDim.
  RlsEstimator(int dim, double forgetting, const Matrix& weight = Matrix(),
               const Vector& initial = Vector(), const Matrix& initial_covariance = Matrix());

  // One sample: H (m x dim), y (m). A sample with NaN/inf in H or y, or one whose innovation
  // matrix is numerically not positive definite, is rejected: the state is left unchanged, the
  // matching counter is increased and false is returned. Throws std::invalid_argument on a
  // shape mismatch or more than kMaxDim rows.
  bool update(const Eigen::Ref<const Matrix>& H, const Eigen::Ref<const Vector>& y);

  // Back to x_0, P_0 and zero counters.
  void reset();

  int dim() const { return dim_; }
  // Measurement size fixed by the weight, or -1 if D = I of any size.
  int measurement_dim() const { return has_weight_ ? static_cast<int>(weight_inv_.rows()) : -1; }
  double forgetting() const { return alpha_; }
  const Vector& estimate() const { return x_; }
  const Matrix& covariance() const { return P_; }
  std::int64_t accepted() const { return accepted_; }
  std::int64_t rejected_nonfinite() const { return rejected_nonfinite_; }
  std::int64_t rejected_numerical() const { return rejected_numerical_; }
  // Updates after which P had lost positive definiteness in rounding and was rebuilt.
  std::int64_t covariance_repairs() const { return covariance_repairs_; }

 private:
  static constexpr int kFixed = 24;  // the hexapod: 6 base + 18 foot-force components
  template <int N, int M>
  bool step(const Eigen::Ref<const Matrix>& H, const Eigen::Ref<const Vector>& y);
  void repair_covariance(const Matrix& previous, const Matrix& gain, const Matrix& H,
                         const Matrix& r);

  int dim_;
  double alpha_;
  bool has_weight_;
  Matrix weight_inv_;  // D^-1 (m x m) when a weight was given
  Vector x0_;
  Matrix P0_;
  Vector x_;
  Matrix P_;
  std::int64_t accepted_ = 0;
  std::int64_t rejected_nonfinite_ = 0;
  std::int64_t rejected_numerical_ = 0;
  std::int64_t covariance_repairs_ = 0;
};

}  // namespace hexguide
