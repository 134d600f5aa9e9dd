// See trace_kernel.hpp; each step mirrors the Python function of loadopt_ros/search/tracing.py
// (or problem.py, objectives.py) named in its comment.
#include "trace_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <pinocchio/algorithm/rnea.hpp>

namespace loadopt {

namespace {

TaskSpec ik_spec(const TraceSpec& spec, int n) {
  TaskSpec t;
  t.fixed = spec.fixed;
  t.tol = Eigen::VectorXd(0);
  t.lo = Eigen::VectorXd::Constant(n, -std::numeric_limits<double>::infinity());
  t.hi = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  t.lo_in = t.lo;
  t.hi_in = t.hi;
  return t;
}

// objectives.force_scale
double force_scale(const Eigen::VectorXd& G, const Eigen::VectorXd& a, const TraceSpec& sp) {
  const double inf = std::numeric_limits<double>::infinity();
  double s = inf, over = -inf;
  bool any = false;
  for (Eigen::Index i = 0; i < G.size(); ++i) {
    const double T = sp.tau_max[i];
    if (!(sp.weights[i] > 0.0) || !std::isfinite(T)) continue;
    any = true;
    const double ai = std::abs(a[i]);
    const double u = ai > 1e-12 ? (T - (a[i] > 0 ? 1.0 : -1.0) * G[i]) / ai : inf;
    s = std::min(s, u);
    over = std::max(over, (std::abs(G[i]) - T) / T);
  }
  if (!any) return inf;
  if (over > 0) return std::min(s, 0.0) - over;
  return s;
}

}  // namespace

TraceKernel::TraceKernel(std::shared_ptr<const Kinematics> kin, TraceSpec spec)
    : kin_(kin), ik_(kin, ik_spec(spec, kin->nq())), spec_(std::move(spec)) {
  n_ = kin_->nq();
  m_ = static_cast<int>(spec_.fixed.size());
  if (m_ != n_ - 1) {
    throw std::invalid_argument("native trace: " + std::to_string(m_) + " held rows on " +
                                std::to_string(n_) + " joints (only a 1-D self-motion)");
  }
  const auto check = [&](Eigen::Index size, const char* name) {
    if (size != n_) {
      throw std::invalid_argument(std::string("native trace: ") + name + " has " +
                                  std::to_string(size) + " values, the model " +
                                  std::to_string(n_) + " joints");
    }
  };
  check(spec_.box_lo.size(), "box_lo");
  check(spec_.box_hi.size(), "box_hi");
  check(spec_.periodic.size(), "periodic");
  check(spec_.weights.size(), "weights");
  check(spec_.tau_max.size(), "tau_max");
  if (spec_.objective < 0 || spec_.objective > 2) {
    throw std::invalid_argument("native trace: objective code " +
                                std::to_string(spec_.objective) + " is not 0, 1 or 2");
  }
  qc_.resize(n_);
  tn_.resize(n_);
  r_.resize(m_);
  Je_.resize(6, n_);
  J_.resize(6, n_);
  Jf_.resize(m_, n_);
  A_.resize(n_, n_);
}

// Problem.held_jacobian
void TraceKernel::held_jacobian(const Eigen::VectorXd& q, const Eigen::Vector3d& p_target,
                                const Eigen::Matrix3d& R_target_T) {
  ik_.error_jacobian(q, p_target, R_target_T, e_, Je_, J_);
  for (int i = 0; i < m_; ++i) {
    r_[i] = e_[spec_.fixed[static_cast<std::size_t>(i)]];
    Jf_.row(i) = Je_.row(spec_.fixed[static_cast<std::size_t>(i)]);
  }
}

// tracing.correct (with min_norm_step)
bool TraceKernel::correct(const Eigen::VectorXd& qp, const Eigen::Vector3d& p_target,
                          const Eigen::Matrix3d& R_target_T) {
  double prev = std::numeric_limits<double>::infinity();
  qc_ = qp;
  for (int it = 0; it < 8; ++it) {
    held_jacobian(qc_, p_target, R_target_T);
    const double rn = r_.cwiseAbs().maxCoeff();
    if (rn <= 1e-8) return true;
    if (rn > 0.5 * prev) return false;
    prev = rn;
    const Eigen::MatrixXd JJt = Jf_ * Jf_.transpose();
    Eigen::LLT<Eigen::MatrixXd> llt(JJt);
    if (llt.info() == Eigen::Success) {
      qc_ -= Jf_.transpose() * llt.solve(r_);
    } else {
      qc_ -= Jf_.bdcSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(r_);
    }
  }
  held_jacobian(qc_, p_target, R_target_T);
  return r_.cwiseAbs().maxCoeff() <= 1e-6;
}

// tracing.tangent (m = n - 1: the LU solve)
bool TraceKernel::tangent(const Eigen::VectorXd& t_prev) {
  A_.topRows(m_) = Jf_;
  A_.row(m_) = t_prev.transpose();
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(A_);
  const auto& U = lu.matrixLU();
  for (int i = 0; i < n_; ++i) {
    if (U(i, i) == 0.0) return false;  // dgesv's info > 0
  }
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n_);
  b[m_] = 1.0;
  tn_ = lu.solve(b);
  const double nt = std::sqrt(tn_.dot(tn_));
  if (!std::isfinite(nt) || nt < 1e-9) return false;
  tn_ /= nt;
  return true;
}

// TaskManifold.in_box (JointMargin.admissible, slack 1e-9)
bool TraceKernel::in_box(const Eigen::VectorXd& q) const {
  return (spec_.box_lo - q).maxCoeff() <= 1e-9 && (q - spec_.box_hi).maxCoeff() <= 1e-9;
}

// norm(wrapped_diff(a, b))
double TraceKernel::wrapped_norm(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  double s2 = 0.0;
  for (int i = 0; i < n_; ++i) {
    double d = a[i] - b[i];
    if (spec_.periodic[i]) d = std::atan2(std::sin(d), std::cos(d));
    s2 += d * d;
  }
  return std::sqrt(s2);
}

// Problem.cost_at's cost (objectives.cost at tau = G + J^T w)
double TraceKernel::cost(const Eigen::VectorXd& q, const Matrix6Xd& J) {
  const Eigen::VectorXd G = pinocchio::computeGeneralizedGravity(kin_->model, kin_->scratch(), q);
  const Eigen::VectorXd a = J.transpose() * spec_.wrench;
  const Eigen::VectorXd tau = G + a;
  if (spec_.objective == 0) {
    return std::sqrt(spec_.weights.dot(tau.cwiseProduct(tau)));
  }
  if (spec_.objective == 1) {
    return (spec_.weights.array() * tau.array().abs() / spec_.tau_max.array()).maxCoeff();
  }
  return -force_scale(G, a, spec_);
}

// the loop of tracing.trace_self_motion for one direction, every point taken as admissible
// as state.ok_prev says
RunEnd TraceKernel::run(const RunState& state, const Eigen::VectorXd& q0, const RunLimits& lim,
                        const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T,
                        std::vector<TracePoint>& out) {
  Eigen::VectorXd q = state.q, t = state.t, kappa = state.kappa;
  bool has_kappa = state.has_kappa;
  double s = state.s, h = state.h;
  const bool fine = lim.fine > 0.0;
  int points = 0;
  for (int it = 0; it < lim.max_iters; ++it) {
    Eigen::VectorXd qp = q + h * t;
    if (has_kappa) qp += (0.5 * h * h) * kappa;
    const bool okc = correct(qp, p_target, R_target_T);
    if (!okc || !tangent(t) || tn_.dot(t) < 0.5) {
      if (h > lim.step / 16) {
        h *= 0.5;
        continue;
      }
      return RunEnd::kStop;
    }
    if (!in_box(qc_)) return RunEnd::kStop;
    TracePoint p;
    p.cost = cost(qc_, J_);
    const double ds = wrapped_norm(qc_, q);
    s += lim.sign * ds;
    if (ds > 1e-12) {
      kappa = (tn_ - t) / ds;
      has_kappa = true;
    }
    q = qc_;
    t = tn_;
    p.q = q;
    p.t = t;
    p.kappa = has_kappa ? kappa : Eigen::VectorXd::Zero(n_);
    p.has_kappa = has_kappa;
    p.s = s;
    p.h = h;
    p.iters = it + 1;
    p.e = e_;
    p.J = J_;
    out.push_back(std::move(p));
    h = std::min(state.ok_prev || !fine ? lim.step : std::min(lim.step, lim.fine), 1.5 * h);
    if (std::abs(s) > 3 * lim.step && wrapped_norm(q, q0) < 0.75 * lim.step) {
      return RunEnd::kClosed;
    }
    if (++points >= lim.max_points) return RunEnd::kPoints;
  }
  return RunEnd::kIters;
}

}  // namespace loadopt
