#include "hexguide/rls.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace hexguide {
namespace {

template <typename Derived>
bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  // (m - m) is zero for finite entries and NaN for NaN/inf, so one reduction checks both.
  return ((m.array() - m.array()).abs() == 0.0).all();
}

// Symmetric positive definite within rounding: symmetric to a relative 1e-9 and Cholesky works.
bool is_spd(const Eigen::MatrixXd& m) {
  if (!all_finite(m)) return false;
  const double scale = m.cwiseAbs().maxCoeff();
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (m + m.transpose()));
  return llt.info() == Eigen::Success;
}

std::string shape(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  return "(" + std::to_string(m.rows()) + ", " + std::to_string(m.cols()) + ")";
}

}  // namespace

RlsEstimator::RlsEstimator(int dim, double forgetting, const Matrix& weight, const Vector& initial,
                           const Matrix& initial_covariance)
    : dim_(dim), alpha_(forgetting), has_weight_(weight.size() > 0) {
  if (dim < 1 || dim > kMaxDim) {
    throw std::invalid_argument("dim must be in [1, " + std::to_string(kMaxDim) + "], got " +
                                std::to_string(dim) +
                                " (the filter keeps dim x dim matrices and costs O(dim^3) per "
                                "update)");
  }
  if (!(forgetting > 0.0 && forgetting <= 1.0)) {
    throw std::invalid_argument("forgetting must be in (0, 1], got " + std::to_string(forgetting));
  }
  if (has_weight_) {
    if (weight.rows() > kMaxDim || weight.cols() > kMaxDim) {
      throw std::invalid_argument("weight must be at most " + std::to_string(kMaxDim) + " x " +
                                  std::to_string(kMaxDim) + ", got shape " + shape(weight));
    }
    if (weight.rows() != weight.cols()) {
      throw std::invalid_argument("weight must be square, got shape " + shape(weight));
    }
    if (!is_spd(weight)) {
      throw std::invalid_argument("weight must be symmetric positive definite");
    }
    const Matrix sym = 0.5 * (weight + weight.transpose());
    weight_inv_ = sym.llt().solve(Matrix::Identity(sym.rows(), sym.cols()));
    weight_inv_ = 0.5 * (weight_inv_ + weight_inv_.transpose()).eval();
  }
  if (initial.size() == 0) {
    x0_ = Vector::Zero(dim);
  } else if (initial.size() != dim) {
    throw std::invalid_argument("initial must have shape (" + std::to_string(dim) + ",), got (" +
                                std::to_string(initial.size()) + ",)");
  } else if (!all_finite(initial)) {
    throw std::invalid_argument("initial must be finite (no NaN or inf)");
  } else {
    x0_ = initial;
  }
  if (initial_covariance.size() == 0) {
    P0_ = Matrix::Identity(dim, dim);
  } else if (initial_covariance.rows() != dim || initial_covariance.cols() != dim) {
    throw std::invalid_argument("initial_covariance must have shape (" + std::to_string(dim) +
                                ", " + std::to_string(dim) + "), got " + shape(initial_covariance));
  } else if (!is_spd(initial_covariance)) {
    throw std::invalid_argument("initial_covariance must be symmetric positive definite");
  } else {
    P0_ = 0.5 * (initial_covariance + initial_covariance.transpose());
  }
  reset();
}

void RlsEstimator::reset() {
  x_ = x0_;
  P_ = P0_;
  accepted_ = rejected_nonfinite_ = rejected_numerical_ = covariance_repairs_ = 0;
}

bool RlsEstimator::update(const Eigen::Ref<const Matrix>& H, const Eigen::Ref<const Vector>& y) {
  const Eigen::Index m = H.rows();
  if (m > kMaxDim) {
    throw std::invalid_argument("H must have at most " + std::to_string(kMaxDim) +
                                " rows (the innovation matrix is m x m), got shape " + shape(H));
  }
  if (H.cols() != dim_ || m < 1 || (has_weight_ && m != weight_inv_.rows())) {
    const std::string rows = has_weight_ ? std::to_string(weight_inv_.rows()) : std::string("m");
    throw std::invalid_argument("H must have shape (" + rows + ", " + std::to_string(dim_) +
                                "), got " + shape(H));
  }
  if (y.size() != m) {
    throw std::invalid_argument("y must have shape (" + std::to_string(m) + ",), got (" +
                                std::to_string(y.size()) + ",)");
  }
  if (!all_finite(H) || !all_finite(y)) {
    ++rejected_nonfinite_;
    return false;
  }

  if (dim_ == kFixed && m == kFixed) {
    return step<kFixed, kFixed>(H, y);
  }
  return step<Eigen::Dynamic, Eigen::Dynamic>(H, y);
}

template <int N, int M>
bool RlsEstimator::step(const Eigen::Ref<const Matrix>& H, const Eigen::Ref<const Vector>& y) {
  // The hexapod's 24 x 24 case runs on fixed-size types (unrolled, no heap); any other size
  // on the same code with dynamic types.
  using MatNN = Eigen::Matrix<double, N, N>;
  using MatMN = Eigen::Matrix<double, M, N>;
  using MatMM = Eigen::Matrix<double, M, M>;
  using VecM = Eigen::Matrix<double, M, 1>;
  using VecN = Eigen::Matrix<double, N, 1>;
  const Eigen::Index m = H.rows();
  const MatMN h = H;
  // G^T = L^-1 (H P) with S = L L^T; K S K^T = G G^T and K e = G (L^-1 e).
  MatMN gt = h * P_;
  MatMM s = gt * h.transpose();
  if (has_weight_) {
    s += alpha_ * weight_inv_;
  } else {
    s.diagonal().array() += alpha_;
  }
  // Overflow (inf/NaN) slips through Cholesky's pivot test, so check for it explicitly.
  const Eigen::LLT<MatMM> llt(s);
  if (!all_finite(s) || llt.info() != Eigen::Success) {
    ++rejected_numerical_;
    return false;
  }
  llt.matrixL().solveInPlace(gt);
  VecM e = y - h * x_;
  llt.matrixL().solveInPlace(e);
  const VecN x_new = x_ + gt.transpose() * e;
  if (!all_finite(x_new)) {
    ++rejected_numerical_;
    return false;
  }
  // P_new = (P - G G^T) / alpha on the lower triangle, mirrored, so it is exactly symmetric.
  MatNN p_new = P_;
  p_new.template selfadjointView<Eigen::Lower>().rankUpdate(gt.transpose(), -1.0);
  p_new.template triangularView<Eigen::StrictlyUpper>() = p_new.transpose();
  p_new /= alpha_;
  if (!all_finite(p_new)) {
    ++rejected_numerical_;
    return false;
  }
  if (Eigen::LLT<MatNN>(p_new).info() == Eigen::Success) {
    P_ = p_new;
  } else {
    // Rounding cancelled a direction of P (a very precise measurement along a poorly known
    // direction): rebuild it in Joseph form, a sum of PSD terms, from the previous P.
    const Matrix gain = llt.matrixU().solve(gt).transpose();  // K = G L^-1
    const Matrix r =
        has_weight_ ? Matrix(alpha_ * weight_inv_) : Matrix(alpha_ * Matrix::Identity(m, m));
    repair_covariance(P_, gain, H, r);
  }
  x_ = x_new;
  ++accepted_;
  return true;
}

void RlsEstimator::repair_covariance(const Matrix& previous, const Matrix& gain, const Matrix& H,
                                     const Matrix& r) {
  ++covariance_repairs_;
  Matrix a = Matrix::Identity(dim_, dim_);
  a.noalias() -= gain * H;
  Matrix p = a * previous * a.transpose() + gain * r * gain.transpose();
  p = 0.5 * (p + p.transpose()).eval() / alpha_;
  Eigen::LLT<Matrix> check(p);
  if (check.info() != Eigen::Success) {
    // Last resort: clip the spectrum to a floor relative to its largest eigenvalue.
    Eigen::SelfAdjointEigenSolver<Matrix> eig(p);
    Vector values = eig.eigenvalues();
    const double floor =
        std::max(values.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min()) * 1e-14;
    values = values.cwiseMax(floor);
    p = eig.eigenvectors() * values.asDiagonal() * eig.eigenvectors().transpose();
    p = 0.5 * (p + p.transpose()).eval();
  }
  P_ = p;
}

}  // namespace hexguide
