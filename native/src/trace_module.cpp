// Python bindings of the compiled self-motion trace (loadopt_ros._native.TraceKernel);
// loadopt_ros/search/tracing.py is the only caller and documents the contract.
#include "trace_module.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "trace_kernel.hpp"

namespace py = pybind11;

namespace loadopt {

namespace {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void check_size(const Eigen::VectorXd& v, int n, const char* name) {
  if (v.size() != n) {
    throw std::invalid_argument(std::string("native trace: ") + name + " has " +
                                std::to_string(v.size()) + " values, the model " +
                                std::to_string(n) + " joints");
  }
}

// (end, Q, T, K, has_kappa, S, H, iters, E, J, C) of the points of one run (k rows each).
py::tuple run(TraceKernel& self, const Eigen::VectorXd& q, const Eigen::VectorXd& t,
              const Eigen::VectorXd& kappa, bool has_kappa, double s, double h, bool ok_prev,
              const Eigen::VectorXd& q0, double sign, double step, double fine, int max_iters,
              int max_points, const Eigen::Vector3d& p_target,
              const Eigen::Matrix3d& R_target_T) {
  const int n = self.nq();
  check_size(q, n, "q");
  check_size(t, n, "t");
  check_size(kappa, n, "kappa");
  check_size(q0, n, "q0");
  if (!(step > 0.0)) throw std::invalid_argument("native trace: step must be > 0");
  if (max_points < 1) throw std::invalid_argument("native trace: max_points must be >= 1");
  RunState st{q, t, kappa, has_kappa, s, h, ok_prev};
  RunLimits lim{sign, step, fine, max_iters, max_points};
  std::vector<TracePoint> pts;
  RunEnd end;
  {
    py::gil_scoped_release nogil;  // the kernels compute in their thread's Data
    end = self.run(st, q0, lim, p_target, R_target_T, pts);
  }
  const auto k = static_cast<py::ssize_t>(pts.size());
  py::array_t<double> Q({k, py::ssize_t(n)}), T({k, py::ssize_t(n)}), K({k, py::ssize_t(n)});
  py::array_t<bool> HK(k);
  py::array_t<double> S(k), H(k), C(k), E({k, py::ssize_t(6)});
  py::array_t<int> IT(k);
  py::array_t<double> J({k, py::ssize_t(6), py::ssize_t(n)});
  for (py::ssize_t i = 0; i < k; ++i) {
    const TracePoint& p = pts[static_cast<std::size_t>(i)];
    Eigen::Map<Eigen::VectorXd>(Q.mutable_data(i, 0), n) = p.q;
    Eigen::Map<Eigen::VectorXd>(T.mutable_data(i, 0), n) = p.t;
    Eigen::Map<Eigen::VectorXd>(K.mutable_data(i, 0), n) = p.kappa;
    Eigen::Map<Vector6d>(E.mutable_data(i, 0)) = p.e;
    Eigen::Map<RowMatrixXd>(J.mutable_data(i, 0, 0), 6, n) = p.J;
    *HK.mutable_data(i) = p.has_kappa;
    *S.mutable_data(i) = p.s;
    *H.mutable_data(i) = p.h;
    *C.mutable_data(i) = p.cost;
    *IT.mutable_data(i) = p.iters;
  }
  return py::make_tuple(static_cast<int>(end), Q, T, K, HK, S, H, IT, E, J, C);
}

}  // namespace

void bind_trace(py::module_& mod) {
  py::class_<TraceKernel>(mod, "TraceKernel")
      .def(py::init([](std::shared_ptr<Kinematics> kin, std::vector<int> fixed,
                       Eigen::VectorXd box_lo, Eigen::VectorXd box_hi,
                       std::vector<bool> periodic, Vector6d wrench, Eigen::VectorXd weights,
                       Eigen::VectorXd tau_max, int objective) {
             TraceSpec spec;
             spec.fixed = std::move(fixed);
             spec.box_lo = std::move(box_lo);
             spec.box_hi = std::move(box_hi);
             spec.periodic.resize(static_cast<Eigen::Index>(periodic.size()));
             for (std::size_t i = 0; i < periodic.size(); ++i) {
               spec.periodic[static_cast<Eigen::Index>(i)] = periodic[i];
             }
             spec.wrench = wrench;
             spec.weights = std::move(weights);
             spec.tau_max = std::move(tau_max);
             spec.objective = objective;
             return TraceKernel(std::move(kin), std::move(spec));
           }),
           py::arg("kinematics"), py::arg("fixed"), py::arg("box_lo"), py::arg("box_hi"),
           py::arg("periodic"), py::arg("wrench"), py::arg("weights"), py::arg("tau_max"),
           py::arg("objective"))
      .def("run", &run, py::arg("q"), py::arg("t"), py::arg("kappa"), py::arg("has_kappa"),
           py::arg("s"), py::arg("h"), py::arg("ok_prev"), py::arg("q0"), py::arg("sign"),
           py::arg("step"), py::arg("fine"), py::arg("max_iters"), py::arg("max_points"),
           py::arg("p_target"), py::arg("R_target_T"))
      .def(
          "cost",
          [](TraceKernel& self, const Eigen::VectorXd& q, const RowMatrixXd& J) {
            check_size(q, self.nq(), "q");
            if (J.rows() != 6 || J.cols() != self.nq()) {
              throw std::invalid_argument("native trace: J must be 6 x " +
                                          std::to_string(self.nq()));
            }
            return self.cost(q, Matrix6Xd(J));
          },
          py::arg("q"), py::arg("J"));
}

}  // namespace loadopt
