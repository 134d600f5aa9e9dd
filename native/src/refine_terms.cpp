// See refine_terms.hpp; the steps follow loadopt_ros/statics.py load_terms and _twists line by
// line, with the same products (no FP contraction: the same bits on every x86-64 CPU).
#include "refine_terms.hpp"

#include <stdexcept>
#include <string>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/spatial.hpp>

namespace loadopt {

namespace {
Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d s;
  s << 0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0;
  return s;
}
}  // namespace

RefineTerms::RefineTerms(std::shared_ptr<const Kinematics> kin, const Eigen::MatrixXd& ancestor)
    : kin_(std::move(kin)), ancestor_(ancestor) {
  n_ = kin_->nq();
  if (ancestor_.rows() != n_ || ancestor_.cols() != n_) {
    throw std::invalid_argument("native refine terms: ancestor must be " + std::to_string(n_) +
                                " x " + std::to_string(n_));
  }
  S_.setZero(6, n_);
  dG_.setZero(n_, n_);
}

void RefineTerms::compute(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& F,
                          const Eigen::Vector3d& M, const Eigen::Vector3d& p_target,
                          const Eigen::Matrix3d& R_target_T, LoadTermsOut& out) {
  const Kinematics& k = *kin_;
  pinocchio::Data& data = k.scratch();
  if (q.size() != n_) {
    throw std::invalid_argument("native refine terms: q has " + std::to_string(q.size()) +
                                " values, the model " + std::to_string(n_) + " joints");
  }
  // G, then dG (whose pass leaves the joint placements and Jacobians of q in data)
  out.G = pinocchio::computeGeneralizedGravity(k.model, data, q);
  dG_.setZero();
  pinocchio::computeGeneralizedGravityDerivatives(k.model, data, q, dG_);
  out.dG = dG_;
  // _twists(joint_jacobians=False)
  pinocchio::updateFramePlacements(k.model, data);
  S_.setZero();
  pinocchio::getFrameJacobian(k.model, data, k.tcp, pinocchio::WORLD, S_);
  const pinocchio::SE3& oMf = data.oMf[k.tcp];
  const Eigen::Vector3d p = oMf.translation();
  const Eigen::MatrixXd v = S_.topRows<3>();     // 3 x n (columns v_i)
  const Eigen::MatrixXd om = S_.bottomRows<3>();  // 3 x n (columns w_i)
  Eigen::MatrixXd dp(3, n_);                      // v_i + w_i x p
  for (int i = 0; i < n_; ++i) {
    const Eigen::Vector3d w = om.col(i);
    dp.col(i) = v.col(i) + w.cross(p);
  }
  const Eigen::Vector3d Mo = M + p.cross(F);
  out.a = v.transpose() * F + om.transpose() * Mo;
  const Eigen::Matrix3d SF = skew(F);
  const Eigen::MatrixXd dS =
      ((v.transpose() * SF) * om + (om.transpose() * SF) * v + (om.transpose() * skew(Mo)) * om)
          .cwiseProduct(ancestor_);
  const Eigen::MatrixXd dW = (om.transpose() * SF.transpose()) * dp;
  out.da = dS + dW;
  out.J.resize(6, n_);
  if (k.base_is_root) {
    out.p = oMf.translation();
    out.R = oMf.rotation();
    out.J.topRows(3) = dp;
    out.J.bottomRows(3) = om;
  } else {
    out.p = k.R_base_T * (oMf.translation() - k.p_base);
    out.R = k.R_base_T * oMf.rotation();
    out.J.topRows(3) = k.R_base_T * dp;
    out.J.bottomRows(3) = k.R_base_T * om;
  }
  out.tau = out.G + out.a;
  out.dtau = out.dG + out.da;
  // manifold.pose_error and pose_error_jacobian (the IK kernel's error_jacobian)
  const Eigen::Matrix3d Re = out.R * R_target_T;
  out.e.head<3>() = out.p - p_target;
  out.e.tail<3>() = pinocchio::log3(Re);
  Eigen::Matrix3d Jl;
  pinocchio::Jlog3(Re, Jl);
  const Eigen::Matrix3d JlRt = Jl * Re.transpose();
  out.Je.resize(6, n_);
  out.Je.topRows(3) = out.J.topRows(3);
  out.Je.bottomRows(3) = JlRt * out.J.bottomRows(3);
}

}  // namespace loadopt

namespace loadopt {

RefineIterate::RefineIterate(std::shared_ptr<const Kinematics> kin,
                             const Eigen::MatrixXd& ancestor)
    : terms_(std::move(kin), ancestor), n_(terms_.nq()) {
  F_.setZero();
  M_.setZero();
  p_target_.setZero();
  R_target_T_.setIdentity();
}

void RefineIterate::configure(const Eigen::Vector3d& F, const Eigen::Vector3d& M,
                              const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T,
                              const std::vector<int>& held, int objective,
                              const std::vector<int>& sel, const Eigen::VectorXd& k,
                              const Eigen::VectorXd& T, const Eigen::VectorXd& weights,
                              double scale, int epigraph_row) {
  const std::string what = "native refine iterate: ";
  if (objective < kRms || objective > kForce) {
    throw std::invalid_argument(what + "objective must be 0 (rms), 1 (max) or 2 (force), got " +
                                std::to_string(objective));
  }
  for (int h : held) {
    if (h < 0 || h > 5) {
      throw std::invalid_argument(what + "a held row must be in 0..5, got " + std::to_string(h));
    }
  }
  for (int s : sel) {
    if (s < 0 || s >= n_) {
      throw std::invalid_argument(what + "a selected joint must be in 0.." +
                                  std::to_string(n_ - 1) + ", got " + std::to_string(s));
    }
  }
  const long ns = long(sel.size());
  if (objective != kRms && (k.size() != ns || T.size() != ns)) {
    throw std::invalid_argument(what + "k and T must have one value per selected joint (" +
                                std::to_string(ns) + "), got " + std::to_string(k.size()) +
                                " and " + std::to_string(T.size()));
  }
  if (objective == kRms && (weights.size() != n_ || !(scale > 0.0))) {
    throw std::invalid_argument(what + "rms needs " + std::to_string(n_) +
                                " weights and a positive scale, got " +
                                std::to_string(weights.size()) + " and " + std::to_string(scale));
  }
  if (objective != kRms && epigraph_row < int(held.size())) {
    throw std::invalid_argument(what + "the epigraph rows must follow the " +
                                std::to_string(held.size()) + " held rows, got row " +
                                std::to_string(epigraph_row));
  }
  F_ = F;
  M_ = M;
  p_target_ = p_target;
  R_target_T_ = R_target_T;
  held_ = held;
  objective_ = objective;
  sel_ = sel;
  k_ = k;
  T_ = T;
  weights_ = weights;
  scale_ = scale;
  epigraph_row_ = epigraph_row;
}

void RefineIterate::set_scale(double scale) {
  if (!(scale > 0.0)) {
    throw std::invalid_argument("native refine iterate: the scale must be positive, got " +
                                std::to_string(scale));
  }
  scale_ = scale;
}

void RefineIterate::set_epigraph_row(int row) {
  if (row < int(held_.size())) {
    throw std::invalid_argument("native refine iterate: the epigraph rows must follow the " +
                                std::to_string(held_.size()) + " held rows, got row " +
                                std::to_string(row));
  }
  epigraph_row_ = row;
}

bool RefineIterate::compute(const Eigen::Ref<const Eigen::VectorXd>& x) {
  if (x.size() != nx()) {
    throw std::invalid_argument("native refine iterate: x has " + std::to_string(x.size()) +
                                " values, the problem " + std::to_string(nx()));
  }
  if (!x.allFinite()) return false;
  terms_.compute(x.head(n_), F_, M_, p_target_, R_target_T_, out_);
  t_ = objective_ == kRms ? 0.0 : x[n_];
  return true;
}

double RefineIterate::values(double* d) const {
  for (size_t r = 0; r < held_.size(); ++r) d[r] = out_.e[held_[r]];
  const size_t ns = sel_.size();
  if (objective_ == kRms) return rms_value();
  double* c = d + epigraph_row_;
  for (size_t i = 0; i < ns; ++i) {
    const int s = sel_[i];
    if (objective_ == kMax) {  // t -+ k tau
      const double kt = k_[i] * (out_.G[s] + out_.a[s]);
      c[i] = t_ - kt;
      c[ns + i] = t_ + kt;
    } else {  // 1 -+ (G + t a) / T
      const double tau = (out_.G[s] + t_ * out_.a[s]) / T_[i];
      c[i] = 1.0 - tau;
      c[ns + i] = 1.0 + tau;
    }
  }
  return objective_ == kMax ? t_ : -1.0 * t_;
}

double RefineIterate::rms_value() const {  // objectives.rms_squared_gradient
  double f = 0.0;
  for (int i = 0; i < n_; ++i) f += (weights_[i] * out_.tau[i]) * out_.tau[i];
  return f / scale_;
}

void RefineIterate::gradient(double* g) const {
  if (objective_ == kRms) {  // 2 (lambda tau)^T dtau / scale
    for (int j = 0; j < n_; ++j) {
      double s = 0.0;
      for (int i = 0; i < n_; ++i) s += (2.0 * (weights_[i] * out_.tau[i])) * out_.dtau(i, j);
      g[j] = s / scale_;
    }
  } else {
    for (int j = 0; j < n_; ++j) g[j] = 0.0;
    g[n_] = objective_ == kMax ? 1.0 : -1.0;
  }
}

double RefineIterate::objective(double* g) const {
  gradient(g);
  if (objective_ == kRms) return rms_value();
  return objective_ == kMax ? t_ : -1.0 * t_;
}

void RefineIterate::derivatives(double* g, double* C, long ldc) const {
  const int nx_ = nx();
  gradient(g);
  for (size_t r = 0; r < held_.size(); ++r) {
    for (int j = 0; j < n_; ++j) C[r + j * ldc] = out_.Je(held_[r], j);
    for (int j = n_; j < nx_; ++j) C[r + j * ldc] = 0.0;
  }
  if (objective_ == kRms) return;
  const size_t ns = sel_.size();
  double* c = C + epigraph_row_;
  for (size_t i = 0; i < ns; ++i) {
    const int s = sel_[i];
    for (int j = 0; j < n_; ++j) {
      double v;
      if (objective_ == kMax) {
        v = k_[i] * (out_.dG(s, j) + out_.da(s, j));
      } else {
        v = (out_.dG(s, j) + t_ * out_.da(s, j)) / T_[i];
      }
      c[i + j * ldc] = -v;
      c[ns + i + j * ldc] = v;
    }
    if (objective_ == kMax) {
      c[i + n_ * ldc] = 1.0;
      c[ns + i + n_ * ldc] = 1.0;
    } else {
      const double aT = out_.a[s] / T_[i];
      c[i + n_ * ldc] = -aT;
      c[ns + i + n_ * ldc] = aT;
    }
  }
}

}  // namespace loadopt
