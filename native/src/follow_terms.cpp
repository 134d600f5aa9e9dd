// See follow_terms.hpp; each block names the Python lines of loadopt_ros/statics.py or
// loadopt_ros/manifold.py it mirrors, so that the two can be read side by side.
#include "follow_terms.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/spatial.hpp>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

namespace loadopt {

namespace {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// rows i of X (n x 3) crossed with a: X_i x a
Eigen::MatrixXd cross_rows(const Eigen::MatrixXd& X, const Eigen::Vector3d& a) {
  Eigen::MatrixXd out(X.rows(), 3);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    out.row(i) = Eigen::Vector3d(X.row(i).transpose()).cross(a).transpose();
  }
  return out;
}

}  // namespace

FollowTerms::FollowTerms(std::shared_ptr<const Kinematics> kin, const Eigen::MatrixXd& ancestor)
    : kin_(std::move(kin)), ancestor_(ancestor), n_(kin_->nq()) {
  if (ancestor_.rows() != n_ || ancestor_.cols() != n_) {
    throw std::invalid_argument("native follow terms: ancestor must be " + std::to_string(n_) +
                                " x " + std::to_string(n_) + ", got " +
                                std::to_string(ancestor_.rows()) + " x " +
                                std::to_string(ancestor_.cols()));
  }
  G.resize(n_);
  a.resize(n_);
  dG.resize(n_, n_);
  da.resize(n_, n_);
  J.resize(6, n_);
  Je.resize(6, n_);
  S_.resize(6, n_);
  om_.resize(n_, 3);
  v_.resize(n_, 3);
  dp_.resize(n_, 3);
}

void FollowTerms::compute(const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Matrix<double, 6, 1>& w, const Eigen::Vector3d& p_target,
                          const Eigen::Matrix3d& R_target_T) {
  const Kinematics& k = *kin_;
  pinocchio::Data& data = k.scratch();
  // load_terms: dG (and G in data.g) from the derivatives' pass, which leaves the joint
  // placements and Jacobians of q in data; _twists: the frame placement and WORLD twists
  dG.setZero();
  pinocchio::computeGeneralizedGravityDerivatives(k.model, data, q, dG);
  G = data.g;
  pinocchio::updateFramePlacements(k.model, data);
  S_.setZero();
  pinocchio::getFrameJacobian(k.model, data, k.tcp, pinocchio::WORLD, S_);
  const pinocchio::SE3& oMf = data.oMf[k.tcp];
  const Eigen::Vector3d pw = oMf.translation();
  v_ = S_.topRows<3>().transpose();
  om_ = S_.bottomRows<3>().transpose();
  dp_ = v_ + cross_rows(om_, pw);  // v_i + w_i x p
  // _world_wrench, then a = v F + om Mo and da = dS + dW
  const Eigen::Matrix3d Rb = k.R_base_T.transpose();
  const Eigen::Vector3d F = Rb * w.head<3>();
  const Eigen::Vector3d M = Rb * w.tail<3>();
  const Eigen::Vector3d Mo = M + pw.cross(F);
  a = v_ * F + om_ * Mo;
  const Eigen::MatrixXd vF = cross_rows(v_, F), omF = cross_rows(om_, F);
  const Eigen::MatrixXd omMo = cross_rows(om_, Mo);
  da = (vF * om_.transpose() + omF * v_.transpose() + omMo * om_.transpose())
           .cwiseProduct(ancestor_);
  da.noalias() -= omF * dp_.transpose();  // (F x w_i) . dp_k = -(w_i x F) . dp_k
  // the TCP pose and Jacobian in base axes
  if (k.base_is_root) {
    p = pw;
    R = oMf.rotation();
    J.topRows<3>() = dp_.transpose();
    J.bottomRows<3>() = om_.transpose();
  } else {
    p.noalias() = k.R_base_T * (pw - k.p_base);
    R.noalias() = k.R_base_T * oMf.rotation();
    J.topRows<3>().noalias() = k.R_base_T * dp_.transpose();
    J.bottomRows<3>().noalias() = k.R_base_T * om_.transpose();
  }
  // TaskManifold.error_and_jacobian
  const Eigen::Matrix3d Re = R * R_target_T;
  e.head<3>() = p - p_target;
  e.tail<3>() = pinocchio::log3(Re);
  Eigen::Matrix3d Jl;
  pinocchio::Jlog3(Re, Jl);
  const Eigen::Matrix3d JlRt = Jl * Re.transpose();
  Je.topRows<3>() = J.topRows<3>();
  Je.bottomRows<3>().noalias() = JlRt * J.bottomRows<3>();
  if (!fixed_.empty()) held_steps();
}

void FollowTerms::set_held(const std::vector<int>& fixed, double cos_min, double damping,
                           double gain) {
  if (!fixed.empty() && static_cast<int>(fixed.size()) != n_ - 1) {
    throw std::invalid_argument("native follow terms: " + std::to_string(fixed.size()) +
                                " held rows, the null direction needs n - 1 = " +
                                std::to_string(n_ - 1));
  }
  for (int k : fixed) {
    if (k < 0 || k > 5) {
      throw std::invalid_argument("native follow terms: pose component " + std::to_string(k) +
                                  " is not in 0..5");
    }
  }
  fixed_ = fixed;
  cos_min_ = cos_min;
  damping_ = damping;
  gain_ = gain;
  const int m = static_cast<int>(fixed_.size());
  Jf_.resize(m, n_);
  ef_.resize(m);
  rhs_ = Eigen::MatrixXd::Zero(m, m + 1);
  rhs_.rightCols(m).setIdentity();
  t.resize(n_);
  dq_t.resize(n_);
  U.resize(m, m);
}

// descent.null_direction, then follower._pose_correction's first solve
void FollowTerms::held_steps() {
  const int m = static_cast<int>(fixed_.size());
  for (int i = 0; i < m; ++i) {
    Jf_.row(i) = Je.row(fixed_[i]);
    ef_[i] = e[fixed_[i]];
  }
  top = std::sqrt(Jf_.squaredNorm());
  valid = false;
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(Jf_.leftCols(m));
  bool singular = false;
  for (int i = 0; i < m; ++i) singular = singular || lu.matrixLU()(i, i) == 0.0;
  if (!singular) {
    rhs_.col(0) = -Jf_.col(m);
    const Eigen::MatrixXd x = lu.solve(rhs_);
    const double nt = std::sqrt(1.0 + x.col(0).squaredNorm());
    const double fro = std::sqrt(x.rightCols(m).squaredNorm());
    if (std::isfinite(nt) && std::isfinite(fro) && fro > 0.0 && !(1.0 < cos_min_ * nt)) {
      t.head(m) = x.col(0) / nt;
      t[m] = 1.0 / nt;
      lower = 1.0 / fro;
      valid = true;
    }
  }
  Eigen::MatrixXd A = Jf_ * Jf_.transpose();
  A.diagonal().array() += damping_;
  llt_.compute(A);
  chol_ok = llt_.info() == Eigen::Success;
  if (chol_ok) {
    dq_t.noalias() = -gain_ * (Jf_.transpose() * llt_.solve(ef_));
    U = llt_.matrixU();
  }
}

// follower.py _linear_reprojection with _boxed_correction (its usual path: no joint pushed past
// its limit by the correction, the damping without an extra term, the last factor again)
int FollowTerms::linear_reprojection(const Eigen::Ref<const Eigen::VectorXd>& q,
                                     const Eigen::Ref<const Eigen::VectorXd>& dq,
                                     const Eigen::Ref<const Eigen::VectorXd>& lo,
                                     const Eigen::Ref<const Eigen::VectorXd>& hi,
                                     const Eigen::Ref<const Eigen::VectorXd>& vdt,
                                     double linear_step) {
  if ((dq.array().abs() > linear_step).any()) return 0;
  const int m = static_cast<int>(fixed_.size());
  const Vector6d e1 = e + Je * dq;
  Eigen::VectorXd ec(m);
  for (int i = 0; i < m; ++i) ec[i] = e1[fixed_[i]];
  const Eigen::VectorXd q1 = q + dq;
  const Eigen::VectorXd lo_p = lo.cwiseMin(q), hi_p = hi.cwiseMax(q);
  const Eigen::VectorXd room_lo = (lo_p - q1).cwiseMin(0.0);
  const Eigen::VectorXd room_hi = (hi_p - q1).cwiseMax(0.0);
  const Eigen::VectorXd dq_c = -gain_ * (Jf_.transpose() * llt_.solve(ec));
  if ((dq_c.array() > room_hi.array()).any() || (dq_c.array() < room_lo.array()).any()) {
    return -1;
  }
  const Eigen::VectorXd blo = (q - vdt).cwiseMax(lo_p), bhi = (q + vdt).cwiseMin(hi_p);
  double c = 1.0;
  for (int i = 0; i < n_; ++i) {
    double r = 1.0;
    if (dq_c[i] > 0) {
      r = (bhi[i] - q1[i]) / dq_c[i];
    } else if (dq_c[i] < 0) {
      r = (blo[i] - q1[i]) / dq_c[i];
    }
    c = r < c ? r : c;
  }
  c = c > 0.0 ? c : 0.0;
  clipped = c < 1.0;
  q2 = q1 + c * dq_c;
  const Eigen::VectorXd d = q2 - q;
  if ((d.array().abs() > linear_step).any()) return 0;
  e2 = e + Je * d;
  return 1;
}

namespace {

// (G, dG, a, da, tau, dtau, p, R, J, e, Je, held) at q: statics.LoadTerms' nine fields in
// their order, the task error and its Jacobian, then the held rows' outputs (None without)
pybind11::tuple terms(FollowTerms& self, const Eigen::VectorXd& q,
                      const Eigen::Matrix<double, 6, 1>& w, const Eigen::Vector3d& p_target,
                      const Eigen::Matrix3d& R_target_T) {
  const int n = self.nq();
  if (q.size() != n) {
    throw std::invalid_argument("native follow terms: q has " + std::to_string(q.size()) +
                                " values, the model " + std::to_string(n) + " joints");
  }
  {
    pybind11::gil_scoped_release nogil;  // it computes in its thread's Data
    self.compute(q, w, p_target, R_target_T);
  }
  const Eigen::VectorXd tau = self.G + self.a;
  const RowMatrixXd dtau = self.dG + self.da;
  pybind11::object held = pybind11::none();
  if (self.has_held()) {
    // (t or None, lower, top, dq_t or None, U or None)
    pybind11::object t = pybind11::none(), dq = pybind11::none(), U = pybind11::none();
    if (self.valid) t = pybind11::cast(self.t);
    if (self.chol_ok) {
      dq = pybind11::cast(self.dq_t);
      U = pybind11::cast(RowMatrixXd(self.U));
    }
    held = pybind11::make_tuple(t, self.lower, self.top, dq, U);
  }
  return pybind11::make_tuple(self.G, RowMatrixXd(self.dG), self.a, RowMatrixXd(self.da), tau,
                              dtau, self.p, RowMatrixXd(self.R), RowMatrixXd(self.J),
                              Eigen::VectorXd(self.e), RowMatrixXd(self.Je), held);
}

}  // namespace

void bind_follow_terms(pybind11::module_& mod) {
  namespace py = pybind11;
  py::class_<FollowTerms>(mod, "FollowTerms")
      .def(py::init<std::shared_ptr<Kinematics>, const Eigen::MatrixXd&>(),
           py::arg("kinematics"), py::arg("ancestor"))
      .def_property_readonly("nq", &FollowTerms::nq)
      .def(
          "linear_reprojection",
          [](FollowTerms& self, const Eigen::VectorXd& q, const Eigen::VectorXd& dq,
             const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const Eigen::VectorXd& vdt,
             double linear_step) -> py::object {
            const int n = self.nq();
            if (!self.has_held() || q.size() != n || dq.size() != n || lo.size() != n ||
                hi.size() != n || vdt.size() != n) {
              throw std::invalid_argument("native follow terms: linear_reprojection needs held "
                                          "rows and n values per argument");
            }
            const int status = self.linear_reprojection(q, dq, lo, hi, vdt, linear_step);
            if (status < 0) return py::none();
            if (status == 0) return py::make_tuple(false);
            return py::make_tuple(true, self.q2, Eigen::VectorXd(self.e2), self.clipped);
          },
          py::arg("q"), py::arg("dq_t"), py::arg("lo"), py::arg("hi"), py::arg("vdt"),
          py::arg("linear_step"))
      .def("set_held", &FollowTerms::set_held, py::arg("fixed"), py::arg("cos_min"),
           py::arg("damping"), py::arg("gain"))
      .def("terms", &terms, py::arg("q"), py::arg("wrench"), py::arg("p_target"),
           py::arg("R_target_T"));
}

}  // namespace loadopt
