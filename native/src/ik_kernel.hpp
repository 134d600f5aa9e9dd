// The Levenberg-Marquardt IK of loadopt_ros.manifold.TaskManifold.project_many, compiled.
//
// Same algorithm and conventions as the Python iteration (loadopt_ros/manifold.py owns them):
// e(q) = [p(q) - p*, log3(R(q) R*^T)] (m, rad) in base axes; residual rows = the held components,
// then the bounded free components pulled back while they exceed their tolerance; damping
// lambda = 0.1 |r|^2 + 1e-9; joint-limit active set with at most two re-solves; step length <= 1;
// clamp to the joint box; a seed whose residual has not halved in 4 iterations is given up.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <pinocchio/multibody.hpp>

namespace loadopt {

using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The kinematic model of one robot (read-only, shared by the task kernels of that robot), and
// the pinocchio Data its kernels compute in: one per thread, shared by the kernels of this robot
// on that thread. A kernel uses it only within one call (it computes what it reads there), so
// the kernels need none of their own: a path keeps a kernel per waypoint, and a Data of a
// 7-joint arm is ~100 KB.
struct Kinematics {
  pinocchio::Model model;
  pinocchio::FrameIndex tcp = 0;
  bool base_is_root = true;
  Eigen::Matrix3d R_base_T = Eigen::Matrix3d::Identity();  // base <- world
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();          // base origin in the world (m)

  // model_text: pinocchio's Model::saveToString; tcp: the TCP frame's index; R_base, p_base:
  // the base frame's pose in the world (identity for a root base).
  Kinematics(const std::string& model_text, std::size_t tcp_frame, const Eigen::Matrix3d& R_base,
             const Eigen::Vector3d& p_base_world);
  int nq() const { return model.nq; }

  // The calling thread's Data of this model (made on its first call from that thread).
  pinocchio::Data& scratch() const;

 private:
  std::uint64_t id_;  // unique over the process's Kinematics (the thread's last-used cache key)
  mutable std::mutex mutex_;
  mutable std::unordered_map<std::thread::id, std::unique_ptr<pinocchio::Data>> scratch_;
};

// The IK data of one (robot, task): residual rows, joint box.
struct TaskSpec {
  std::vector<int> fixed;    // held pose components (0..5)
  std::vector<int> bounded;  // bounded free components (0..5)
  Eigen::VectorXd tol;       // their tolerances (m | rad)
  Eigen::VectorXd lo, hi;    // limits minus zeta1 (rad | m; may be infinite)
  Eigen::VectorXd lo_in, hi_in;  // "at a limit" thresholds of the active set
};

class IkKernel {
 public:
  IkKernel(std::shared_ptr<const Kinematics> kin, TaskSpec spec);

  // e, Je = de/dq, J (base-axes LOCAL_WORLD_ALIGNED TCP Jacobian) at q for the target (p*, R*^T).
  void error_jacobian(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& p_target,
                      const Eigen::Matrix3d& R_target_T, Vector6d& e, Matrix6Xd& Je,
                      Matrix6Xd& J);

  // The iterations for one seed q (in place); e and J at the final q.
  void iterate(Eigen::Ref<Eigen::VectorXd> q, int max_iter, double tol,
               const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T, Vector6d& e,
               Matrix6Xd& J);

  int nq() const { return n_; }

 private:
  double held_rows(const Vector6d& e, const Matrix6Xd& Je);  // fills res_, Jr_; returns |r|^2
  void lm_step(const Eigen::VectorXd& q, double r2);          // fills dq_
  // dq_ = -Jr^T (Jr Jr^T + lam I)^-1 r
  void damped_step(const Eigen::MatrixXd& Jr, double lam);
  void freeze_outward(double lam);

  std::shared_ptr<const Kinematics> kin_;
  TaskSpec spec_;
  int n_, m_;
  Eigen::VectorXd res_, dq_;
  Eigen::MatrixXd Jr_, Jf_, A_;
  Matrix6Xd Je_, J_, Jw_;
  Eigen::Array<bool, Eigen::Dynamic, 1> at_lo_, at_hi_, free_;
};

}  // namespace loadopt
