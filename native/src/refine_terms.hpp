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
#include <vector>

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

// The refinement's SLSQP functions at one iterate x = [q; t] (search/refine.py, objectives.py
// own the formulas): the objective's smooth form f(x) and df/dx, the held task rows e[held] with
// de/dq, and the epigraph rows of ``max`` / ``force`` with d/dq and d/dt, written into SLSQP's
// arrays. The epigraph rows take the operations of objectives.EpigraphRows in its order (the
// same bits); ``rms`` sums in index order (numpy's dot and matrix product leave the order to
// the BLAS kernel: the same value within rounding).
class RefineIterate {
 public:
  enum Objective { kRms = 0, kMax = 1, kForce = 2 };

  RefineIterate(std::shared_ptr<const Kinematics> kin, const Eigen::MatrixXd& ancestor);

  // The problem of one refinement: the wrench (F, M) in WORLD axes, the target (p*, R*^T), the
  // held rows of e, the objective with its selected joints ``sel`` and their k (max: lambda/T)
  // and T (force), rms weights and scale, and the first row of the epigraph block.
  void configure(const Eigen::Vector3d& F, const Eigen::Vector3d& M,
                 const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T,
                 const std::vector<int>& held, int objective, const std::vector<int>& sel,
                 const Eigen::VectorXd& k, const Eigen::VectorXd& T,
                 const Eigen::VectorXd& weights, double scale, int epigraph_row);

  // The rms scale of the next refinement (its other settings as configured).
  void set_scale(double scale);

  // Moves the epigraph block to start at ``row`` (after the held rows and the Python rows).
  void set_epigraph_row(int row);

  // The load terms and task error at q = x[:n] (t = x[n] for the epigraph forms); false, and
  // nothing computed, when x has a non-finite value (the caller's Python terms then).
  bool compute(const Eigen::Ref<const Eigen::VectorXd>& x);

  // f at the last x; the held and epigraph rows of d (SLSQP's constraint values) written.
  double values(double* d) const;
  // f and df/dx (len(x)) at the last x alone.
  double objective(double* g) const;
  // df/dx into g (len(x)); the held and epigraph rows of C (m x len(x), column stride ldc)
  // written, every entry of those rows.
  void derivatives(double* g, double* C, long ldc) const;

  const LoadTermsOut& terms() const { return out_; }
  int nq() const { return n_; }
  int nx() const { return n_ + (objective_ == kRms ? 0 : 1); }
  int epigraph_rows() const { return objective_ == kRms ? 0 : 2 * int(sel_.size()); }
  int held_rows() const { return int(held_.size()); }
  int epigraph_row() const { return epigraph_row_; }

 private:
  double rms_value() const;
  void gradient(double* g) const;

  RefineTerms terms_;
  LoadTermsOut out_;
  int n_;
  Eigen::Vector3d F_, M_, p_target_;
  Eigen::Matrix3d R_target_T_;
  std::vector<int> held_, sel_;
  int objective_ = kRms;
  Eigen::VectorXd k_, T_, weights_;
  double scale_ = 1.0, t_ = 0.0;
  int epigraph_row_ = 0;
};

}  // namespace loadopt
