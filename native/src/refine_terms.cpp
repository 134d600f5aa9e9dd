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
