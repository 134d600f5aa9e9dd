// Python bindings of the compiled load terms (loadopt_ros._native.RefineTerms);
// loadopt_ros/search/native_terms.py is the only caller and documents the contract.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <stdexcept>
#include <string>

#include "refine_terms.hpp"

namespace py = pybind11;

namespace loadopt {

namespace {

py::tuple terms_tuple(const LoadTermsOut& out) {
  return py::make_tuple(out.G, out.dG, out.a, out.da, out.tau, out.dtau, out.p, out.R, out.J,
                        Eigen::VectorXd(out.e), out.Je);
}

// d: SLSQP's constraint values (1-D float64, writeable, at least ``rows`` values).
using Array = py::array_t<double, 0>;  // float64 as it is (no converted copy to write into)

double* row_buffer(Array& d, long rows, const char* name) {
  if (d.ndim() != 1 || !d.writeable() || d.strides(0) != long(sizeof(double)) ||
      d.shape(0) < rows) {
    throw std::invalid_argument(std::string("native refine iterate: ") + name +
                                " must be a writeable contiguous float64 vector of at least " +
                                std::to_string(rows) + " values");
  }
  return d.mutable_data();
}

long needed_rows(const RefineIterate& it) {
  return std::max<long>(it.held_rows(),
                        it.epigraph_rows() ? it.epigraph_row() + it.epigraph_rows() : 0);
}

}  // namespace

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
  py::class_<RefineIterate>(mod, "RefineIterate")
      .def(py::init<std::shared_ptr<Kinematics>, const Eigen::MatrixXd&>(),
           py::arg("kinematics"), py::arg("ancestor"))
      .def(
          "configure",
          [](RefineIterate& self, const Eigen::Vector3d& F, const Eigen::Vector3d& M,
             const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target_T,
             const std::vector<int>& held, int objective, const std::vector<int>& sel,
             const Eigen::VectorXd& k, const Eigen::VectorXd& T, const Eigen::VectorXd& weights,
             double scale, int epigraph_row) {
            self.configure(F, M, p_target, R_target_T, held, objective, sel, k, T, weights, scale,
                           epigraph_row);
          },
          py::arg("F"), py::arg("M"), py::arg("p_target"), py::arg("R_target_T"), py::arg("held"),
          py::arg("objective"), py::arg("sel"), py::arg("k"), py::arg("T"), py::arg("weights"),
          py::arg("scale"), py::arg("epigraph_row"))
      .def("set_scale", &RefineIterate::set_scale, py::arg("scale"))
      .def("set_epigraph_row", &RefineIterate::set_epigraph_row, py::arg("row"))
      .def("compute", &RefineIterate::compute, py::arg("x"))
      .def(
          "values",
          [](const RefineIterate& self, Array d) {
            return self.values(row_buffer(d, needed_rows(self), "d"));
          },
          py::arg("d"))
      .def(
          "derivatives",
          [](const RefineIterate& self, Array C) {
            const long rows = needed_rows(self);
            if (C.ndim() != 2 || !C.writeable() || C.strides(0) != long(sizeof(double)) ||
                C.shape(0) < rows || C.shape(1) != self.nx()) {
              throw std::invalid_argument(
                  "native refine iterate: C must be a writeable Fortran-ordered float64 matrix "
                  "of at least " + std::to_string(rows) + " rows and " +
                  std::to_string(self.nx()) + " columns");
            }
            py::array_t<double> g(self.nx());
            self.derivatives(g.mutable_data(), C.mutable_data(),
                             long(C.strides(1) / long(sizeof(double))));
            return g;
          },
          py::arg("C"))
      .def("objective",
           [](const RefineIterate& self) {
             py::array_t<double> g(self.nx());
             const double f = self.objective(g.mutable_data());
             return py::make_tuple(f, g);
           })
      .def("terms", [](const RefineIterate& self) { return terms_tuple(self.terms()); })
      .def("error_terms", [](const RefineIterate& self) {
        const LoadTermsOut& out = self.terms();
        return py::make_tuple(Eigen::VectorXd(out.e), out.J, out.Je);
      });
}

}  // namespace loadopt
