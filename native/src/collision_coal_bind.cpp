// loadopt_ros._native .coal_distances, .coal_first_collision, .coal_closest: the pybind11 side of
// collision_coal.cpp (arrays in and out; the boost.python objects passed through as PyObject*).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "collision_coal.hpp"
#include "collision_rows.hpp"

namespace py = pybind11;

namespace loadopt {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Index = py::array_t<long long, py::array::c_style | py::array::forcecast>;

void need_vector(const py::array& a, const char* fn, const char* name) {
  if (a.ndim() != 1) {
    throw std::invalid_argument(std::string(fn) + ": " + name + " must be a vector, got " +
                                std::to_string(a.ndim()) + " dimensions");
  }
}

py::tuple coal_distances(py::object geom, py::object gdata, const Index& idx) {
  need_vector(idx, "coal_distances", "idx");
  const auto n = static_cast<std::size_t>(idx.shape(0));
  py::array_t<double> d(static_cast<py::ssize_t>(n));
  py::array_t<double> W({static_cast<py::ssize_t>(n), py::ssize_t{3}, py::ssize_t{3}});
  coal_pairs::distances(geom.ptr(), gdata.ptr(), idx.data(), n, d.mutable_data(),
                        W.mutable_data());
  return py::make_tuple(std::move(d), std::move(W));
}

long long coal_first_collision(py::object geom, py::object gdata, const Index& order) {
  need_vector(order, "coal_first_collision", "order");
  return coal_pairs::first_collision(geom.ptr(), gdata.ptr(), order.data(),
                                     static_cast<std::size_t>(order.shape(0)));
}

py::tuple coal_closest(py::object geom, py::object gdata, const Index& order,
                       const Array& bound) {
  need_vector(order, "coal_closest", "order");
  need_vector(bound, "coal_closest", "bound");
  double best = 0.0;
  const long long k =
      coal_pairs::closest(geom.ptr(), gdata.ptr(), order.data(),
                          static_cast<std::size_t>(order.shape(0)), bound.data(),
                          static_cast<std::size_t>(bound.shape(0)), &best);
  return py::make_tuple(k, best);
}

py::array_t<double> joint_homogeneous(py::object data) {
  const auto n = coal_pairs::joint_homogeneous(data.ptr(), nullptr);
  py::array_t<double> H({static_cast<py::ssize_t>(n), py::ssize_t{4}, py::ssize_t{4}});
  coal_pairs::joint_homogeneous(data.ptr(), H.mutable_data());
  return H;
}

// PairSet.distances after the forward kinematics and geometry placements, in one call: the sphere
// bounds at data's joint placements, the motion bound's choice of the pairs that need coal,
// coal's distances of those (with their witness data) and the motion-bound references kept; the
// same functions in the same order as the Python steps, so the same bits. The arrays that do
// not change within a solve (the broad phase's, thr = margin + CUTOFF, L, usable) are held.
class PairQueries {
 public:
  PairQueries(py::object geom, py::object sphere, rows::Array thr, rows::Array L,
              rows::Array usable, rows::Array S1, rows::Array S2)
      : geom_(std::move(geom)),
        joint_(sphere.attr("_joint")),
        centres_(sphere.attr("centres")),
        I_(sphere.attr("_I")),
        J_(sphere.attr("_J")),
        rr_(sphere.attr("_rr")),
        pk_(sphere.attr("_pk")),
        pplane_(sphere.attr("_pplane")),
        pother_(sphere.attr("_pother")),
        pn_(sphere.attr("_pn")),
        ph_(sphere.attr("_ph")),
        rother_(sphere.attr("_rother")),
        thr_(std::move(thr)),
        L_(std::move(L)),
        usable_(std::move(usable)),
        S1_(std::move(S1)),
        S2_(std::move(S2)) {}

  // (d, near, W) at q (qpin: its pinocchio coordinates; the joint and geometry placements are
  // left at it); Qref, dref: the motion bound's references (in place).
  py::tuple step(py::object model, py::object data, py::object gdata, const rows::Array& qpin,
                 const rows::Array& q, py::array Qref, py::array dref) const {
    place(model, data, gdata, qpin);
    rows::Array d = bounds(data);
    rows::Index near(near_pairs(d, thr_, L_, q, Qref, dref));
    const auto n = static_cast<std::size_t>(near.shape(0));
    py::array_t<double> W({static_cast<py::ssize_t>(n), py::ssize_t{3}, py::ssize_t{3}});
    std::vector<double> dk(n);
    coal_pairs::distances(geom_.ptr(), gdata.ptr(), near.data(), n, dk.data(),
                          W.mutable_data());
    double* dd = d.mutable_data();
    for (std::size_t i = 0; i < n; ++i) dd[near.data()[i]] = dk[i];
    keep_far(near, d, thr_, usable_, q, std::move(Qref), std::move(dref));
    return py::make_tuple(std::move(d), std::move(near), std::move(W));
  }

  // PairSet.collides with the sphere prefilter: the pairs whose sphere bound at data's
  // placements is below limit (one per pair, m), closest bound first (ties in index order, as
  // numpy's stable argsort), asked of coal in turn until one collides.
  bool collides(py::object model, py::object data, py::object gdata, const rows::Array& qpin,
                const rows::Array& limit) const {
    place(model, data, gdata, qpin);
    const py::ssize_t pairs = thr_.shape(0);
    if (limit.ndim() != 1 || limit.shape(0) != pairs) {
      throw std::invalid_argument("PairQueries.collides: limit must have one entry per pair");
    }
    const rows::Array d = bounds(data);
    const double* b = d.data();
    const double* lim = limit.data();
    std::vector<long long> cand;
    for (py::ssize_t k = 0; k < pairs; ++k) {
      if (b[k] < lim[k]) cand.push_back(k);
    }
    std::stable_sort(cand.begin(), cand.end(),
                     [b](long long i, long long j) { return b[i] < b[j]; });
    return coal_pairs::first_collision(geom_.ptr(), gdata.ptr(), cand.data(), cand.size()) >= 0;
  }

  // PairSet.jacobian from step's d, near and W and the WORLD joint Jacobian Jw (6 x nv): the
  // pairs of near with d < thr get pair_rows' row, the others 0 (pairs x ncols).
  py::array_t<double> jacobian(const rows::Array& Jw, const rows::Array& d,
                               const rows::Index& near, const rows::Array& W,
                               py::ssize_t ncols) const {
    const py::ssize_t pairs = thr_.shape(0), n = near.shape(0);
    if (d.ndim() != 1 || d.shape(0) != pairs || W.ndim() != 3 || W.shape(0) != n ||
        near.ndim() != 1) {
      throw std::invalid_argument("PairQueries.jacobian: inconsistent array shapes");
    }
    std::vector<long long> sel;
    const long long* nk = near.data();
    for (py::ssize_t i = 0; i < n; ++i) {
      if (nk[i] < 0 || nk[i] >= pairs) {
        throw std::invalid_argument("PairQueries.jacobian: pair index " +
                                    std::to_string(nk[i]) + " outside 0.." +
                                    std::to_string(pairs - 1));
      }
      if (d.data()[nk[i]] < thr_.data()[nk[i]]) sel.push_back(i);
    }
    const auto k = static_cast<py::ssize_t>(sel.size());
    rows::Array Ws({k, py::ssize_t{3}, py::ssize_t{3}});
    rows::Index idx(k);
    for (py::ssize_t r = 0; r < k; ++r) {
      std::copy(W.data() + 9 * sel[r], W.data() + 9 * sel[r] + 9, Ws.mutable_data() + 9 * r);
      idx.mutable_data()[r] = nk[sel[r]];
    }
    py::array_t<double> J({pairs, ncols});
    std::fill(J.mutable_data(), J.mutable_data() + pairs * ncols, 0.0);
    if (k == 0) return J;
    rows::Array R(pair_rows(Ws, Jw, S1_, S2_, idx));
    const py::ssize_t nv = R.shape(1);
    if (nv != ncols) {
      throw std::invalid_argument("PairQueries.jacobian: " + std::to_string(nv) +
                                  " Jacobian columns for " + std::to_string(ncols));
    }
    for (py::ssize_t r = 0; r < k; ++r) {
      std::copy(R.data() + nv * r, R.data() + nv * (r + 1),
                J.mutable_data() + ncols * idx.data()[r]);
    }
    return J;
  }

 private:
  void place(const py::object& model, const py::object& data, const py::object& gdata,
             const rows::Array& qpin) const {
    if (qpin.ndim() != 1) throw std::invalid_argument("PairQueries: q must be a vector");
    coal_pairs::place(model.ptr(), data.ptr(), geom_.ptr(), gdata.ptr(), qpin.data(),
                      static_cast<std::size_t>(qpin.shape(0)));
  }

  // The sphere bounds of every pair at data's joint placements (m).
  rows::Array bounds(py::object data) const {
    const auto nj = coal_pairs::joint_homogeneous(data.ptr(), nullptr);
    rows::Array H({static_cast<py::ssize_t>(nj), py::ssize_t{4}, py::ssize_t{4}});
    coal_pairs::joint_homogeneous(data.ptr(), H.mutable_data());
    return rows::Array(sphere_bounds(H, joint_, centres_, I_, J_, rr_, pk_, pplane_, pother_,
                                     pn_, ph_, rother_));
  }

  py::object geom_;
  rows::Index joint_;
  rows::Array centres_;
  rows::Index I_, J_;
  rows::Array rr_;
  rows::Index pk_, pplane_, pother_;
  rows::Array pn_, ph_, rother_, thr_, L_, usable_, S1_, S2_;
};

}  // namespace

void add_collision_coal(py::module_& mod) {
  mod.def("coal_distances", &coal_distances, py::arg("geom"), py::arg("gdata"), py::arg("idx"),
          "(d, W): pinocchio.computeDistance of the pairs idx, W per pair (normal, nearest "
          "point 2, nearest point 1) (see PairSet.distances)");
  mod.def("coal_first_collision", &coal_first_collision, py::arg("geom"), py::arg("gdata"),
          py::arg("order"),
          "Position in order of the first pair pinocchio.computeCollision finds in collision, "
          "or -1 (see PairSet.collides)");
  mod.def("coal_closest", &coal_closest, py::arg("geom"), py::arg("gdata"), py::arg("order"),
          py::arg("bound"),
          "(pair, distance) of the smallest distance, visiting order while bound is below the "
          "best (see PairSet.closest)");
  mod.def("joint_homogeneous", &joint_homogeneous, py::arg("data"),
          "The joint placements oMi of a pinocchio.Data as njoints x 4 x 4 homogeneous "
          "matrices (see broadphase.SphereBounds)");
  py::class_<PairQueries>(mod, "PairQueries",
                          "PairSet.distances' compiled steps after the placements")
      .def(py::init<py::object, py::object, rows::Array, rows::Array, rows::Array, rows::Array,
                    rows::Array>(),
           py::arg("geom"), py::arg("sphere"), py::arg("thr"), py::arg("L"), py::arg("usable"),
           py::arg("S1"), py::arg("S2"))
      .def("collides", &PairQueries::collides, py::arg("model"), py::arg("data"),
           py::arg("gdata"), py::arg("qpin"), py::arg("limit"),
           "coal's collision test of the pairs whose sphere bound is below limit, closest "
           "first (see PairSet.collides)")
      .def("jacobian", &PairQueries::jacobian, py::arg("Jw"), py::arg("d"), py::arg("near"),
           py::arg("W"), py::arg("ncols"),
           "d value / d q (pairs x ncols) from step's d, near, W (see PairSet.jacobian)")
      .def("step", &PairQueries::step, py::arg("model"), py::arg("data"), py::arg("gdata"),
           py::arg("qpin"), py::arg("q"), py::arg("Qref"), py::arg("dref"),
           "(d, near, W): the bounds, the pairs needing coal, their distances and witness "
           "data (see PairSet.distances)");
}

}  // namespace loadopt
