// The predictor-corrector steps of loadopt_ros.search.tracing.trace_self_motion, compiled.
//
// Same algorithm and conventions as the Python loop (loadopt_ros/search/tracing.py owns them):
// predictor q + h t (+ h^2/2 kappa once a curvature estimate exists); corrector: min-norm Newton
// onto the held rows (Cholesky of Jf Jf^T, least squares where it is not positive definite; at
// most 8 iterations, given up when the residual does not halve, 1e-8 to converge, 1e-6 to
// accept after the last); tangent: the LU solve of [Jf; t_prev] t = e_m, normalised; a tangent
// turned by more than 60 degrees or a failed corrector halves h (down to step / 16, then the
// direction ends); the joint box ends it too; the cost tau = G + J^T w and its objective at each
// point; the closure test. Admissibility (constraints, collisions) is the caller's: the run
// assumes every point is admissible as the previous one was (``ok_prev``), and the caller
// checks the returned points in order and re-runs from the first one where that was wrong.
// Only for one-dimensional self-motions (Jf m x n with m = n - 1).
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <pinocchio/multibody.hpp>

#include "ik_kernel.hpp"

namespace loadopt {

// The task data of one traced problem (units as in loadopt_ros.search.problem.Problem).
struct TraceSpec {
  std::vector<int> fixed;          // held pose components (0..5), n - 1 of them
  Eigen::VectorXd box_lo, box_hi;  // joint box (rad | m; periodic joints unbounded)
  Eigen::Array<bool, Eigen::Dynamic, 1> periodic;  // differences wrapped to (-pi, pi]
  Vector6d wrench;                 // w in base axes (N, N m)
  Eigen::VectorXd weights;         // objective weights (n)
  Eigen::VectorXd tau_max;         // effort limits (n; N m | N, may be infinite)
  int objective = 0;               // 0 rms, 1 max, 2 force (loadopt_ros.objectives)
};

// Where one run ended.
enum class RunEnd : int {
  kPoints = 0,  // max_points returned: the caller continues
  kIters = 1,   // the iterations allowed are spent: the direction ends
  kStop = 2,    // a joint limit or no usable tangent at the smallest step: the direction ends
  kClosed = 3,  // the last point closed the curve
};

// One traced point and the loop state after it.
struct TracePoint {
  Eigen::VectorXd q, t, kappa;  // point, unit tangent, curvature estimate (valid if has_kappa)
  bool has_kappa = false;
  double s = 0.0;       // signed arc length (rad | m)
  double h = 0.0;       // the step that reached the point (rad | m)
  int iters = 0;        // loop iterations of the run up to and including this point
  Vector6d e;           // task error at q
  Matrix6Xd J;          // base-axes TCP Jacobian at q
  double cost = 0.0;    // the objective at q
};

struct RunState {
  Eigen::VectorXd q, t, kappa;
  bool has_kappa = false;
  double s = 0.0, h = 0.0;
  bool ok_prev = true;
};

struct RunLimits {
  double sign = 1.0, step = 0.5, fine = 0.0;  // fine <= 0: none
  int max_iters = 0, max_points = 0;
};

class TraceKernel {
 public:
  TraceKernel(std::shared_ptr<const Kinematics> kin, TraceSpec spec);

  // Steps from ``state`` (the point state.q on the curve) until a RunEnd; points appended.
  RunEnd run(const RunState& state, const Eigen::VectorXd& q0, const RunLimits& lim,
             const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T,
             std::vector<TracePoint>& out);

  // The objective's cost at q with J known (computes G); exposed for the tests.
  double cost(const Eigen::VectorXd& q, const Matrix6Xd& J);

  int nq() const { return n_; }

 private:
  // tracing.correct: fills qc_, e_, J_, Jf_; returns whether it converged.
  bool correct(const Eigen::VectorXd& qp, const Eigen::Vector3d& p_target,
               const Eigen::Matrix3d& R_target_T);
  void held_jacobian(const Eigen::VectorXd& q, const Eigen::Vector3d& p_target,
                     const Eigen::Matrix3d& R_target_T);
  bool tangent(const Eigen::VectorXd& t_prev);  // tracing.tangent: fills tn_
  bool in_box(const Eigen::VectorXd& q) const;
  double wrapped_norm(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;

  std::shared_ptr<const Kinematics> kin_;
  IkKernel ik_;  // its error_jacobian
  TraceSpec spec_;
  int n_, m_;
  Eigen::VectorXd qc_, tn_, r_;
  Vector6d e_;
  Matrix6Xd Je_, J_;
  Eigen::MatrixXd Jf_, A_;
};

}  // namespace loadopt
