// The load terms of loadopt_ros.statics.load_terms at one SLSQP iterate, compiled.
//
// Same formulas and conventions as the Python function (loadopt_ros/statics.py owns them, its
// module docstring derives them): G = gravity loads (pinocchio's computeGeneralizedGravity),
// dG = computeGeneralizedGravityDerivatives, the WORLD twists S_i of the TCP frame Jacobian,
// a = J^T w from the wrench moved to the world origin, da = d(J^T w)/dq from ad(S_k) S_i (k a strict
// ancestor of i) and dp/dq_k; p, R the TCP pose and J the LOCAL_WORLD_ALIGNED TCP Jacobian, all
// in base axes.
#pragma once

#include <memory>

#include <Eigen/Core>
#include <pinocchio/multibody.hpp>

#include "ik_kernel.hpp"

namespace loadopt {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct LoadTermsOut {
  Eigen::VectorXd G, a, tau;  // n; N m | N
  RowMatrixXd dG, da, dtau;   // n x n
  Eigen::Vector3d p;          // TCP position (m), base axes
  Eigen::Matrix3d R;          // TCP rotation, base axes
  RowMatrixXd J;              // 6 x n [linear; angular], LOCAL_WORLD_ALIGNED, base axes
  Vector6d e;                 // task error [p - p*, log3(R R*^T)] (m, rad), base axes
  RowMatrixXd Je;             // de/dq (6 x n), manifold.pose_error_jacobian
};

class RefineTerms {
 public:
  // ancestor(i, k) = 1 where free joint k is a strict ancestor of free joint i (RobotModel).
  RefineTerms(std::shared_ptr<const Kinematics> kin, const Eigen::MatrixXd& ancestor);

  // The terms at q for the wrench (F, M) in WORLD axes (N, N m; M about the TCP), and the task
  // error for the target (p*, R*^T) in base axes.
  void compute(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& F,
               const Eigen::Vector3d& M, const Eigen::Vector3d& p_target,
               const Eigen::Matrix3d& R_target_T, LoadTermsOut& out);

  int nq() const { return n_; }

 private:
  std::shared_ptr<const Kinematics> kin_;
  Eigen::MatrixXd ancestor_;
  int n_;
  pinocchio::Data::Matrix6x S_;
  Eigen::MatrixXd dG_;
};

}  // namespace loadopt
