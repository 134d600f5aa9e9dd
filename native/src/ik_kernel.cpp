// See ik_kernel.hpp; each step mirrors the Python function of loadopt_ros/manifold.py named in
// its comment, so that the two can be read side by side.
#include "ik_kernel.hpp"

#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/spatial.hpp>

namespace loadopt {

namespace {
std::atomic<std::uint64_t> next_kinematics_id{1};
}  // namespace

Kinematics::Kinematics(const std::string& model_text, std::size_t tcp_frame,
                       const Eigen::Matrix3d& R_base, const Eigen::Vector3d& p_base_world)
    : id_(next_kinematics_id.fetch_add(1)) {
  model.loadFromString(model_text);
  if (model.nq != model.nv) {
    throw std::invalid_argument("native IK: the model has nq = " + std::to_string(model.nq) +
                                " != nv = " + std::to_string(model.nv) +
                                " (only the plain layout is supported)");
  }
  if (tcp_frame >= model.frames.size()) {
    throw std::invalid_argument("native IK: TCP frame index " + std::to_string(tcp_frame) +
                                " is not a frame of the model (" +
                                std::to_string(model.frames.size()) + " frames)");
  }
  tcp = tcp_frame;
  R_base_T = R_base.transpose();
  p_base = p_base_world;
  base_is_root = R_base == Eigen::Matrix3d::Identity() && p_base_world.isZero(0.0);
}

pinocchio::Data& Kinematics::scratch() const {
  // the thread's last (Kinematics id, Data): ids are never reused, so a stale entry never matches
  thread_local std::uint64_t last_id = 0;
  thread_local pinocchio::Data* last = nullptr;
  if (last_id == id_) return *last;
  std::lock_guard<std::mutex> lock(mutex_);
  auto& slot = scratch_[std::this_thread::get_id()];
  if (!slot) slot = std::make_unique<pinocchio::Data>(model);
  last_id = id_;
  last = slot.get();
  return *last;
}

IkKernel::IkKernel(std::shared_ptr<const Kinematics> kin, TaskSpec spec)
    : kin_(std::move(kin)), spec_(std::move(spec)) {
  n_ = kin_->nq();
  m_ = static_cast<int>(spec_.fixed.size() + spec_.bounded.size());
  auto check = [&](const Eigen::VectorXd& v, const char* name) {
    if (v.size() != n_) {
      throw std::invalid_argument(std::string("native IK: ") + name + " has " +
                                  std::to_string(v.size()) + " values, the model " +
                                  std::to_string(n_) + " joints");
    }
  };
  check(spec_.lo, "lo");
  check(spec_.hi, "hi");
  check(spec_.lo_in, "lo_in");
  check(spec_.hi_in, "hi_in");
  if (spec_.tol.size() != static_cast<Eigen::Index>(spec_.bounded.size())) {
    throw std::invalid_argument("native IK: one tolerance per bounded component expected");
  }
  for (const auto* rows : {&spec_.fixed, &spec_.bounded}) {
    for (int k : *rows) {
      if (k < 0 || k > 5) {
        throw std::invalid_argument("native IK: pose component " + std::to_string(k) +
                                    " is not in 0..5");
      }
    }
  }
  res_.resize(m_);
  dq_.resize(n_);
  Jr_.resize(m_, n_);
  Jf_.resize(m_, n_);
  A_.resize(m_, m_);
  Je_.resize(6, n_);
  J_.resize(6, n_);
  Jw_.resize(6, n_);
  at_lo_.resize(n_);
  at_hi_.resize(n_);
  free_.resize(n_);
}

// TaskManifold._tcp_state + error_and_jacobian
void IkKernel::error_jacobian(const Eigen::Ref<const Eigen::VectorXd>& q,
                              const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T,
                              Vector6d& e, Matrix6Xd& Je, Matrix6Xd& J) {
  const Kinematics& k = *kin_;
  pinocchio::Data& data = k.scratch();
  Jw_.setZero();
  pinocchio::computeFrameJacobian(k.model, data, q, k.tcp, pinocchio::LOCAL_WORLD_ALIGNED, Jw_);
  const pinocchio::SE3& oMf = data.oMf[k.tcp];
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  if (k.base_is_root) {
    p = oMf.translation();
    R = oMf.rotation();
    J = Jw_;
  } else {
    p.noalias() = k.R_base_T * (oMf.translation() - k.p_base);
    R.noalias() = k.R_base_T * oMf.rotation();
    J.topRows<3>().noalias() = k.R_base_T * Jw_.topRows<3>();
    J.bottomRows<3>().noalias() = k.R_base_T * Jw_.bottomRows<3>();
  }
  const Eigen::Matrix3d Re = R * R_target_T;
  e.head<3>() = p - p_target;
  e.tail<3>() = pinocchio::log3(Re);
  Eigen::Matrix3d Jl;
  pinocchio::Jlog3(Re, Jl);
  const Eigen::Matrix3d JlRt = Jl * Re.transpose();
  Je.topRows<3>() = J.topRows<3>();
  Je.bottomRows<3>().noalias() = JlRt * J.bottomRows<3>();
}

// TaskManifold._held_rows (AxisTolerance.pull_back for the bounded ones)
double IkKernel::held_rows(const Vector6d& e, const Matrix6Xd& Je) {
  int i = 0;
  for (int k : spec_.fixed) {
    res_[i] = e[k];
    Jr_.row(i++) = Je.row(k);
  }
  for (std::size_t b = 0; b < spec_.bounded.size(); ++b) {
    const int k = spec_.bounded[b];
    const double eb = e[k], t = spec_.tol[static_cast<Eigen::Index>(b)];
    if (std::abs(eb) > t) {
      res_[i] = eb - (eb > 0 ? t : -t);
      Jr_.row(i) = Je.row(k);
    } else {
      res_[i] = 0.0;
      Jr_.row(i).setZero();
    }
    ++i;
  }
  return res_.squaredNorm();
}

// _damped_steps for one seed: Cholesky, least squares if numerically singular
void IkKernel::damped_step(const Eigen::MatrixXd& Jr, double lam) {
  A_.noalias() = Jr * Jr.transpose();
  A_.diagonal().array() += lam;
  Eigen::LLT<Eigen::MatrixXd> llt(A_);
  Eigen::VectorXd x;
  if (llt.info() == Eigen::Success) {
    x = llt.solve(res_);
  } else {
    x = A_.bdcSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(res_);
  }
  dq_.noalias() = -(Jr.transpose() * x);
}

// TaskManifold._freeze_outward for one seed
void IkKernel::freeze_outward(double lam) {
  const auto outward = [&]() {
    return (at_lo_ && (dq_.array() < 0.0)) || (at_hi_ && (dq_.array() > 0.0));
  };
  Eigen::Array<bool, Eigen::Dynamic, 1> out = outward();
  if (!out.any()) return;
  free_ = !out;
  for (int pass = 0; pass < 2; ++pass) {
    for (int j = 0; j < n_; ++j) {
      if (free_[j]) {
        Jf_.col(j) = Jr_.col(j);
      } else {
        Jf_.col(j).setZero();
      }
    }
    damped_step(Jf_, lam);
    const Eigen::Array<bool, Eigen::Dynamic, 1> o2 = outward() && free_;
    if (!o2.any()) break;
    free_ = free_ && !o2;
  }
}

// TaskManifold._lm_step for one seed
void IkKernel::lm_step(const Eigen::VectorXd& q, double r2) {
  const double lam = 0.1 * r2 + 1e-9;
  damped_step(Jr_, lam);
  at_lo_ = q.array() <= spec_.lo_in.array();
  at_hi_ = q.array() >= spec_.hi_in.array();
  if (at_lo_.any() || at_hi_.any()) freeze_outward(lam);
  const double nrm = dq_.squaredNorm();
  if (nrm > 1.0) dq_ *= 1.0 / std::sqrt(nrm);
}

// TaskManifold._iterate_one
void IkKernel::iterate(Eigen::Ref<Eigen::VectorXd> q, int max_iter, double tol,
                       const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T,
                       Vector6d& e, Matrix6Xd& J) {
  double best = std::numeric_limits<double>::infinity();
  int stall = 0;
  Eigen::VectorXd qv = q;
  for (int it = 0; it < max_iter; ++it) {
    error_jacobian(qv, p_target, R_target_T, e, Je_, J);
    const double r2 = held_rows(e, Je_);
    if (r2 < 0.5 * best) {
      best = r2;
      stall = 0;
    } else {
      ++stall;
    }
    if (r2 <= tol * tol || (stall >= 4 && r2 > 1e-6)) {
      q = qv;
      return;
    }
    lm_step(qv, r2);
    qv = (qv + dq_).cwiseMax(spec_.lo).cwiseMin(spec_.hi);
  }
  error_jacobian(qv, p_target, R_target_T, e, Je_, J);
  q = qv;
}

}  // namespace loadopt
