// The follow cycle's kinematic terms at q in one compiled call (loadopt_ros._native.FollowTerms).
//
// Same quantities, conventions and units as the Python path of one follow cycle
// (loadopt_ros/statics.py load_terms with gravity_pass=False, then
// loadopt_ros/manifold.py TaskManifold.error_and_jacobian), which stays the fallback and the
// reference (loadopt_ros/online/native_terms.py dispatches; test/test_follow_native_terms.py
// checks both against pinocchio-Python and finite differences):
//   G, dG/dq            pinocchio's computeGeneralizedGravityDerivatives (G from the same pass)
//   a = J^T w, da/dq    from the WORLD joint twists S_i with the wrench at the world origin,
//                       W_o = [F; M + p x F]: a_i = S_i . W_o, dS_i/dq_k = ad(S_k) S_i for k a
//                       strict ancestor of i, dp/dq_k = the TCP point velocity of joint k
//   tau = G + a, dtau = dG + da
//   p, R, J             the TCP pose and LOCAL_WORLD_ALIGNED Jacobian in base axes
//   e, Je               e = [p - p*, log3(R R*^T)], Je = [J_lin; Jlog3(Re) Re^T J_ang]
// w = [F; M] (N, N m) in base axes, the wrench the tool exerts on its environment.
// With held rows set (set_held: m = n - 1 held pose components), also the cycle's first steps
// on them (loadopt_ros/online/descent.py null_direction, follower.py _pose_correction):
//   t, lower            the unit null direction of Jf = [B b] with t[m] > 0 from one LU solve
//                       B x = -b, and 1 / ||B^-1||_F (valid = false where the Python returns None)
//   top                 ||Jf||_F
//   dq_t, U             -gain Jf^T (Jf Jf^T + damping I)^-1 e_f and the upper Cholesky factor
//                       (the damping without its extra term: what the caller uses only where
//                       lower shows sigma_min(Jf) >= SIGMA_DAMP; chol_ok = false if it failed)
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <pinocchio/multibody.hpp>
#include <pybind11/pybind11.h>

#include "ik_kernel.hpp"

namespace loadopt {

class FollowTerms {
 public:
  // kin: the robot's compiled kinematics (plain layout); ancestor (n x n): [i, k] = 1 if joint
  // k is a strict ancestor of joint i (loadopt_ros.model.RobotModel.ancestor).
  FollowTerms(std::shared_ptr<const Kinematics> kin, const Eigen::MatrixXd& ancestor);

  // Everything above at q for the wrench w and the target (p*, R*^T); the outputs are sized by
  // the caller (n, n x n, 3, 3 x 3, 6 x n, 6).
  void compute(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Matrix<double, 6, 1>& w,
               const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T);

  // The held rows (pose components 0..5, n - 1 of them), the COS_MIN of the null direction,
  // the pose correction's damping and gain; an empty ``fixed`` turns the held outputs off.
  void set_held(const std::vector<int>& fixed, double cos_min, double damping, double gain);
  bool has_held() const { return !fixed_.empty(); }

  // follower.py _linear_reprojection from the last compute with held rows (its e, Je and
  // Cholesky factor; the caller checks that the damping had no extra term): 0 where a move
  // leaves linear_step (the Python returns None), 1 with q2, e2 and clipped set, -1 where the
  // correction pushes a joint past its limit (the Python active set: the caller takes it).
  int linear_reprojection(const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Ref<const Eigen::VectorXd>& dq_t,
                          const Eigen::Ref<const Eigen::VectorXd>& lo,
                          const Eigen::Ref<const Eigen::VectorXd>& hi,
                          const Eigen::Ref<const Eigen::VectorXd>& vdt, double linear_step);
  Eigen::VectorXd q2;
  Vector6d e2;
  bool clipped = false;

  int nq() const { return n_; }

  // the outputs of the last compute
  Eigen::VectorXd G, a;
  Eigen::MatrixXd dG, da;
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  Matrix6Xd J, Je;
  Vector6d e;
  bool valid = false, chol_ok = false;  // the held outputs (see above)
  Eigen::VectorXd t, dq_t;
  double lower = 0.0, top = 0.0;
  Eigen::MatrixXd U;

 private:
  void held_steps();
  std::vector<int> fixed_;
  double cos_min_ = 0.2, damping_ = 0.0, gain_ = 1.0;
  Eigen::MatrixXd Jf_, rhs_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd ef_;

  std::shared_ptr<const Kinematics> kin_;
  Eigen::MatrixXd ancestor_;
  int n_;
  Matrix6Xd S_;                 // WORLD twists of the joints at the TCP frame
  Eigen::MatrixXd om_, v_, dp_;  // n x 3: angular and linear parts of S, the TCP velocities
};

// Adds FollowTerms to the module (called from module.cpp).
void bind_follow_terms(pybind11::module_& mod);

}  // namespace loadopt
