// Python bindings of the compiled IK (loadopt_ros._native); loadopt_ros/_native_ik.py is the
// only caller and documents the contract.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "follow_terms.hpp"
#include "ik_kernel.hpp"
#include "trace_module.hpp"

namespace loadopt {
void bind_refine(pybind11::module_& mod);  // refine_bind.cpp
}

namespace py = pybind11;
namespace loadopt {
void add_collision(py::module_& mod);  // collision_rows.cpp
}
using loadopt::IkKernel;
using loadopt::Kinematics;
using loadopt::Matrix6Xd;
using loadopt::Vector6d;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

// Q (k x n, float64, C order, writeable) is updated in place; returns (E k x 6, J k x 6 x n).
py::tuple iterate_many(IkKernel& self, py::array_t<double> Q, int max_iter, double tol,
                       const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T) {
  const int n = self.nq();
  if (Q.ndim() != 2 || Q.shape(1) != n) {
    std::string shape;
    for (py::ssize_t d = 0; d < Q.ndim(); ++d) {
      shape += (d ? " x " : "") + std::to_string(Q.shape(d));
    }
    throw std::invalid_argument("native IK: Q must be k x " + std::to_string(n) + ", got " +
                                (shape.empty() ? "a scalar" : shape));
  }
  if (!(Q.flags() & py::array::c_style) || !Q.writeable()) {
    throw std::invalid_argument("native IK: Q must be a writeable C-ordered float64 array");
  }
  if (max_iter < 0) throw std::invalid_argument("native IK: max_iter must be >= 0");
  const py::ssize_t k = Q.shape(0);
  py::array_t<double> E({k, py::ssize_t(6)});
  py::array_t<double> J({k, py::ssize_t(6), py::ssize_t(n)});
  double* q = Q.mutable_data();
  double* e = E.mutable_data();
  double* jp = J.mutable_data();
  {
    py::gil_scoped_release nogil;  // the kernels compute in their thread's Data
    Vector6d ei;
    Matrix6Xd Ji(6, n);
    for (py::ssize_t i = 0; i < k; ++i) {
      Eigen::Map<Eigen::VectorXd> qi(q + i * n, n);
      self.iterate(qi, max_iter, tol, p_target, R_target_T, ei, Ji);
      Eigen::Map<Vector6d>(e + i * 6) = ei;
      Eigen::Map<Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>>(jp + i * 6 * n, 6, n) =
          Ji;
    }
  }
  return py::make_tuple(E, J);
}

py::tuple error_jacobian(IkKernel& self, const Eigen::VectorXd& q,
                         const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T) {
  const int n = self.nq();
  if (q.size() != n) {
    throw std::invalid_argument("native IK: q has " + std::to_string(q.size()) +
                                " values, the model " + std::to_string(n) + " joints");
  }
  Vector6d e;
  Matrix6Xd Je(6, n), J(6, n);
  self.error_jacobian(q, p_target, R_target_T, e, Je, J);
  return py::make_tuple(Eigen::VectorXd(e), RowMatrixXd(Je), RowMatrixXd(J));
}

}  // namespace

PYBIND11_MODULE(_native, mod) {
  mod.doc() = "loadopt_ros's compiled IK (built from native/; see loadopt_ros/_native_ik.py)";
  py::class_<Kinematics, std::shared_ptr<Kinematics>>(mod, "Kinematics")
      .def(py::init<const std::string&, std::size_t, const Eigen::Matrix3d&,
                    const Eigen::Vector3d&>(),
           py::arg("model_text"), py::arg("tcp_frame"), py::arg("R_base"), py::arg("p_base"))
      .def_property_readonly("nq", &Kinematics::nq)
      .def_readonly("base_is_root", &Kinematics::base_is_root);
  py::class_<IkKernel>(mod, "IkKernel")
      .def(py::init([](std::shared_ptr<Kinematics> kin, std::vector<int> fixed,
                       std::vector<int> bounded, Eigen::VectorXd tol, Eigen::VectorXd lo,
                       Eigen::VectorXd hi, Eigen::VectorXd lo_in, Eigen::VectorXd hi_in) {
             loadopt::TaskSpec spec{std::move(fixed), std::move(bounded), std::move(tol),
                                    std::move(lo), std::move(hi), std::move(lo_in),
                                    std::move(hi_in)};
             return IkKernel(std::move(kin), std::move(spec));
           }),
           py::arg("kinematics"), py::arg("fixed"), py::arg("bounded"), py::arg("tol"),
           py::arg("lo"), py::arg("hi"), py::arg("lo_in"), py::arg("hi_in"))
      .def("iterate_many", &iterate_many, py::arg("Q"), py::arg("max_iter"), py::arg("tol"),
           py::arg("p_target"), py::arg("R_target_T"))
      .def("error_jacobian", &error_jacobian, py::arg("q"), py::arg("p_target"),
           py::arg("R_target_T"));
  loadopt::bind_trace(mod);  // the compiled self-motion trace (trace_module.cpp)
  loadopt::bind_refine(mod);
  loadopt::bind_follow_terms(mod);  // follow_terms.cpp
  loadopt::add_collision(mod);
}
