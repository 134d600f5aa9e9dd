// Python bindings of the compiled load terms (loadopt_ros._native.RefineTerms);
// loadopt_ros/search/native_terms.py is the only caller and documents the contract.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "refine_terms.hpp"

namespace py = pybind11;

namespace loadopt {

void bind_refine(py::module_& mod) {
  py::class_<RefineTerms>(mod, "RefineTerms")
      .def(py::init<std::shared_ptr<Kinematics>, const Eigen::MatrixXd&>(),
           py::arg("kinematics"), py::arg("ancestor"))
      .def(
          "compute",
          [](RefineTerms& self, const Eigen::VectorXd& q, const Eigen::Vector3d& F,
             const Eigen::Vector3d& M, const Eigen::Vector3d& p_target,
             const Eigen::Matrix3d& R_target_T) {
            LoadTermsOut out;
            self.compute(q, F, M, p_target, R_target_T, out);
            return py::make_tuple(out.G, out.dG, out.a, out.da, out.tau, out.dtau, out.p, out.R,
                                  out.J, Eigen::VectorXd(out.e), out.Je);
          },
          py::arg("q"), py::arg("F"), py::arg("M"), py::arg("p_target"), py::arg("R_target_T"));
}

}  // namespace loadopt
