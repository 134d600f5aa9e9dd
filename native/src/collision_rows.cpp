// The distance constraints' gradient rows, sphere bounds and motion bound in C++
// (loadopt_ros._native .pair_rows, .sphere_bounds, .near_pairs, .keep_far). The rows' formula,
// its conventions and the Python fallback are PairSet._rows in
// loadopt_ros/collision/distances.py: for a pair with normal n (from geometry 1 to 2) and
// witness points p1, p2 (world, m), row = n . (J_p2 - J_p1) over nv columns, where pinocchio's
// WORLD-frame joint Jacobian Jw (6 x nv: linear part first) gives n . v_p = n . v + (p x n) . w,
// each side masked by its body's supporting joints (S1, S2: 0/1, pairs x nv). Every sum is taken
// left to right without FP contraction (CMakeLists: -ffp-contract=off), so the rows are the same
// bits on every x86-64 CPU.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "collision_rows.hpp"

namespace py = pybind11;

namespace loadopt {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Index = py::array_t<long long, py::array::c_style | py::array::forcecast>;

std::string shape_of(const py::array& a) {
  std::string s;
  for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? " x " : "") + std::to_string(a.shape(d));
  return s.empty() ? "a scalar" : s;
}

}  // namespace

// W: k x 3 x 3 (per pair: n, p2, p1), Jw: 6 x nv, S1, S2: pairs x nv, idx: k pair indices.
py::array_t<double> pair_rows(const Array& W, const Array& Jw, const Array& S1, const Array& S2,
                              const Index& idx) {
  if (W.ndim() != 3 || W.shape(1) != 3 || W.shape(2) != 3) {
    throw std::invalid_argument("pair_rows: W must be k x 3 x 3, got " + shape_of(W));
  }
  if (Jw.ndim() != 2 || Jw.shape(0) != 6) {
    throw std::invalid_argument("pair_rows: Jw must be 6 x nv, got " + shape_of(Jw));
  }
  const py::ssize_t k = W.shape(0), nv = Jw.shape(1);
  if (S1.ndim() != 2 || S2.ndim() != 2 || S1.shape(1) != nv || S2.shape(1) != nv ||
      S1.shape(0) != S2.shape(0)) {
    throw std::invalid_argument("pair_rows: S1, S2 must be pairs x " + std::to_string(nv) +
                                ", got " + shape_of(S1) + " and " + shape_of(S2));
  }
  if (idx.ndim() != 1 || idx.shape(0) != k) {
    throw std::invalid_argument("pair_rows: idx must have " + std::to_string(k) +
                                " entries, got " + shape_of(idx));
  }
  const py::ssize_t pairs = S1.shape(0);
  auto w = W.unchecked<3>();
  auto J = Jw.unchecked<2>();
  auto s1 = S1.unchecked<2>();
  auto s2 = S2.unchecked<2>();
  auto ix = idx.unchecked<1>();
  for (py::ssize_t i = 0; i < k; ++i) {
    if (ix(i) < 0 || ix(i) >= pairs) {
      throw std::invalid_argument("pair_rows: pair index " + std::to_string(ix(i)) +
                                  " outside 0.." + std::to_string(pairs - 1));
    }
  }
  py::array_t<double> out({k, nv});
  auto o = out.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < k; ++i) {
    const double n0 = w(i, 0, 0), n1 = w(i, 0, 1), n2 = w(i, 0, 2);
    double c2[3], c1[3];  // p2 x n, p1 x n
    for (int s = 0; s < 2; ++s) {
      const double a0 = w(i, 1 + s, 0), a1 = w(i, 1 + s, 1), a2 = w(i, 1 + s, 2);
      double* c = s == 0 ? c2 : c1;
      c[0] = a1 * n2 - a2 * n1;
      c[1] = a2 * n0 - a0 * n2;
      c[2] = a0 * n1 - a1 * n0;
    }
    const py::ssize_t p = ix(i);
    for (py::ssize_t j = 0; j < nv; ++j) {
      const double v = n0 * J(0, j) + n1 * J(1, j) + n2 * J(2, j);
      const double r2 = c2[0] * J(3, j) + c2[1] * J(4, j) + c2[2] * J(5, j);
      const double r1 = c1[0] * J(3, j) + c1[1] * J(4, j) + c1[2] * J(5, j);
      o(i, j) = (v + r2) * s2(p, j) - (v + r1) * s1(p, j);
    }
  }
  return out;
}

// The sphere lower bounds of broadphase.SphereBounds.__call__ (which owns the formula): H, the
// joints' world placements (joints x 4 x 4); per geometry its joint and sphere centre (in the
// joint's frame); per pair the indices I, J and rr = r_I + r_J; the half-space pairs pk with
// their plane's geometry, the other geometry, the plane's normal and offset in the joint's
// frame and the other geometry's radius.
py::array_t<double> sphere_bounds(const Array& H, const Index& joint, const Array& centres,
                                  const Index& I, const Index& J, const Array& rr,
                                  const Index& pk, const Index& pplane, const Index& pother,
                                  const Array& pn, const Array& ph, const Array& rother) {
  if (H.ndim() != 3 || H.shape(1) != 4 || H.shape(2) != 4) {
    throw std::invalid_argument("sphere_bounds: H must be joints x 4 x 4, got " + shape_of(H));
  }
  const py::ssize_t g = joint.shape(0), pairs = I.shape(0), planes = pk.shape(0);
  if (joint.ndim() != 1 || centres.ndim() != 2 || centres.shape(0) != g ||
      centres.shape(1) != 3 || J.shape(0) != pairs || rr.shape(0) != pairs ||
      pplane.shape(0) != planes || pother.shape(0) != planes || ph.shape(0) != planes ||
      rother.shape(0) != planes || pn.ndim() != 2 || pn.shape(0) != planes ||
      pn.shape(1) != 3) {
    throw std::invalid_argument("sphere_bounds: inconsistent array shapes");
  }
  auto h = H.unchecked<3>();
  auto jt = joint.unchecked<1>();
  auto c = centres.unchecked<2>();
  const py::ssize_t joints = H.shape(0);
  std::vector<double> w(3 * g);  // the centres in world axes
  for (py::ssize_t k = 0; k < g; ++k) {
    const py::ssize_t j = jt(k);
    if (j < 0 || j >= joints) {
      throw std::invalid_argument("sphere_bounds: joint index " + std::to_string(j) +
                                  " outside 0.." + std::to_string(joints - 1));
    }
    for (int a = 0; a < 3; ++a) {
      w[3 * k + a] = h(j, a, 0) * c(k, 0) + h(j, a, 1) * c(k, 1) + h(j, a, 2) * c(k, 2) +
                     h(j, a, 3);
    }
  }
  auto check = [g](long long v) {
    if (v < 0 || v >= g) {
      throw std::invalid_argument("sphere_bounds: geometry index " + std::to_string(v) +
                                  " outside 0.." + std::to_string(g - 1));
    }
  };
  auto ii = I.unchecked<1>();
  auto jj = J.unchecked<1>();
  auto r = rr.unchecked<1>();
  py::array_t<double> out(pairs);
  auto o = out.mutable_unchecked<1>();
  for (py::ssize_t k = 0; k < pairs; ++k) {
    check(ii(k));
    check(jj(k));
    const double* a = &w[3 * ii(k)];
    const double* b = &w[3 * jj(k)];
    const double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
    o(k) = std::sqrt(d0 * d0 + d1 * d1 + d2 * d2) - r(k);
  }
  auto kk = pk.unchecked<1>();
  auto pp = pplane.unchecked<1>();
  auto po = pother.unchecked<1>();
  auto n = pn.unchecked<2>();
  auto off = ph.unchecked<1>();
  auto ro = rother.unchecked<1>();
  for (py::ssize_t p = 0; p < planes; ++p) {
    if (kk(p) < 0 || kk(p) >= pairs) {
      throw std::invalid_argument("sphere_bounds: pair index " + std::to_string(kk(p)) +
                                  " outside 0.." + std::to_string(pairs - 1));
    }
    check(pp(p));
    check(po(p));
    const py::ssize_t j = jt(pp(p));
    double nw[3];
    for (int a = 0; a < 3; ++a) {
      nw[a] = h(j, a, 0) * n(p, 0) + h(j, a, 1) * n(p, 1) + h(j, a, 2) * n(p, 2);
    }
    const double hw = off(p) + (nw[0] * h(j, 0, 3) + nw[1] * h(j, 1, 3) + nw[2] * h(j, 2, 3));
    const double* cw = &w[3 * po(p)];
    o(kk(p)) = (nw[0] * cw[0] + nw[1] * cw[1] + nw[2] * cw[2]) - hw - ro(p);
  }
  return out;
}

namespace {

// A writeable C-ordered float64 array of the given shape, changed in place (no copy).
py::array_t<double> inout(py::array a, const char* name, py::ssize_t rows, py::ssize_t cols) {
  const bool ok = py::isinstance<py::array_t<double>>(a) && (a.flags() & py::array::c_style) &&
                  a.writeable() && a.shape(0) == rows && (cols < 0 ? a.ndim() == 1
                                                                   : a.ndim() == 2 &&
                                                                         a.shape(1) == cols);
  if (!ok) {
    throw std::invalid_argument(std::string("motion bound: ") + name +
                                " must be a writeable C-ordered float64 array of " +
                                std::to_string(rows) +
                                (cols < 0 ? "" : " x " + std::to_string(cols)) + ", got " +
                                shape_of(a));
  }
  return py::reinterpret_borrow<py::array_t<double>>(a);
}

}  // namespace

// PairSet.distances' motion bound (broadphase.MotionBounds owns it): for every pair k with
// d[k] < thr[k] (d: the sphere bounds, changed in place), lb = dref[k] - sum_j L[k, j]
// |q_j - Qref[k, j]|; where lb >= thr[k] the pair is far (d[k] = lb), else it is returned
// among the pairs that need coal's exact distance (ascending).
py::array_t<long long> near_pairs(py::array d_in, const Array& thr, const Array& L,
                                  const Array& q, const Array& Qref, const Array& dref) {
  const py::ssize_t pairs = thr.shape(0), nv = q.shape(0);
  auto d_arr = inout(d_in, "d", pairs, -1);
  auto d = d_arr.mutable_unchecked<1>();
  if (thr.ndim() != 1 || q.ndim() != 1 || L.ndim() != 2 || L.shape(0) != pairs ||
      L.shape(1) != nv || Qref.ndim() != 2 || Qref.shape(0) != pairs ||
      Qref.shape(1) != nv || dref.ndim() != 1 || dref.shape(0) != pairs) {
    throw std::invalid_argument("near_pairs: inconsistent array shapes");
  }
  auto t = thr.unchecked<1>();
  auto l = L.unchecked<2>();
  auto qq = q.unchecked<1>();
  auto Q = Qref.unchecked<2>();
  auto r = dref.unchecked<1>();
  std::vector<long long> near;
  for (py::ssize_t k = 0; k < pairs; ++k) {
    if (!(d(k) < t(k))) continue;
    double move = 0.0;
    for (py::ssize_t j = 0; j < nv; ++j) move += l(k, j) * std::fabs(qq(j) - Q(k, j));
    const double lb = r(k) - move;
    if (lb >= t(k)) {
      d(k) = lb;
    } else {
      near.push_back(k);
    }
  }
  py::array_t<long long> out(static_cast<py::ssize_t>(near.size()));
  std::copy(near.begin(), near.end(), out.mutable_data());
  return out;
}

// PairSet._keep_far: the pairs ``near`` whose exact distance d is at or beyond thr and whose
// motion bound is usable keep (q, d) as their reference (Qref, dref changed in place).
void keep_far(const Index& near, const Array& d, const Array& thr, const Array& usable,
              const Array& q, py::array Qref_in, py::array dref_in) {
  const py::ssize_t pairs = thr.shape(0), nv = q.shape(0);
  auto Q_arr = inout(Qref_in, "Qref", pairs, nv);
  auto r_arr = inout(dref_in, "dref", pairs, -1);
  auto Q = Q_arr.mutable_unchecked<2>();
  auto r = r_arr.mutable_unchecked<1>();
  if (d.ndim() != 1 || d.shape(0) != pairs || usable.ndim() != 1 ||
      usable.shape(0) != pairs || near.ndim() != 1) {
    throw std::invalid_argument("keep_far: inconsistent array shapes");
  }
  auto n = near.unchecked<1>();
  auto dd = d.unchecked<1>();
  auto t = thr.unchecked<1>();
  auto u = usable.unchecked<1>();
  auto qq = q.unchecked<1>();
  for (py::ssize_t i = 0; i < n.shape(0); ++i) {
    const long long k = n(i);
    if (k < 0 || k >= pairs) {
      throw std::invalid_argument("keep_far: pair index " + std::to_string(k) + " outside 0.." +
                                  std::to_string(pairs - 1));
    }
    if (dd(k) >= t(k) && u(k) != 0.0) {
      for (py::ssize_t j = 0; j < nv; ++j) Q(k, j) = qq(j);
      r(k) = dd(k);
    }
  }
}

void add_collision_coal(py::module_& mod);  // collision_coal_bind.cpp

void add_collision(py::module_& mod) {
  add_collision_coal(mod);
  mod.def("pair_rows", &pair_rows, py::arg("W"), py::arg("Jw"), py::arg("S1"), py::arg("S2"),
          py::arg("idx"),
          "Gradient rows n . (J_p2 - J_p1) of the distance pairs idx (see PairSet._rows)");
  mod.def("sphere_bounds", &sphere_bounds, py::arg("H"), py::arg("joint"), py::arg("centres"),
          py::arg("I"), py::arg("J"), py::arg("rr"), py::arg("pk"), py::arg("pplane"),
          py::arg("pother"), py::arg("pn"), py::arg("ph"), py::arg("rother"),
          "Sphere lower bounds of the pairs' distances (see broadphase.SphereBounds)");
  mod.def("near_pairs", &near_pairs, py::arg("d"), py::arg("thr"), py::arg("L"), py::arg("q"),
          py::arg("Qref"), py::arg("dref"),
          "The candidate pairs the motion bound does not prove far (see PairSet.distances)");
  mod.def("keep_far", &keep_far, py::arg("near"), py::arg("d"), py::arg("thr"),
          py::arg("usable"), py::arg("q"), py::arg("Qref"), py::arg("dref"),
          "Keeps the exact distances beyond the cutoff as motion-bound references");
}

}  // namespace loadopt
