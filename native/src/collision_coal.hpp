// coal's queries of a PairSet's pairs in one call per iterate (collision_coal.cpp), on the very
// GeometryModel / GeometryData objects of the pin wheel's Python bindings. Plain C++ over
// PyObject*, so that boost.python (collision_coal.cpp) and pybind11 (collision_coal_bind.cpp)
// stay in separate translation units. Every function throws std::invalid_argument naming the bad
// object or pair index.
#pragma once

#include <Python.h>

#include <cstddef>

namespace loadopt {
namespace coal_pairs {

// pinocchio::computeDistance of the pairs idx[0..n): d[i] its min_distance (m), W[9 i ..] its
// witness data (normal, nearest point 2, nearest point 1: world, m), in order.
void distances(PyObject* geom, PyObject* gdata, const long long* idx, std::size_t n, double* d,
               double* W);

// pinocchio::computeCollision of the pairs order[0..n) in turn: the position in order of the
// first pair in collision, or -1.
long long first_collision(PyObject* geom, PyObject* gdata, const long long* order, std::size_t n);

// The pair of smallest min_distance, visiting order[0..n) until bound[order[i]] >= the best
// found (PairSet.closest; bound: one per pair, m): its pair index (-1: none found) and *best
// its distance (m; +inf when none).
long long closest(PyObject* geom, PyObject* gdata, const long long* order, std::size_t n,
                  const double* bound, std::size_t nbound, double* best);

// pinocchio::forwardKinematics(model, data, q) and updateGeometryPlacements(model, data, geom,
// gdata): the library's instances the Python bindings call (q: nq pinocchio coordinates).
void place(PyObject* model, PyObject* data, PyObject* geom, PyObject* gdata, const double* q,
           std::size_t nq);

// The joint placements of a pinocchio Data (after forwardKinematics) as homogeneous matrices:
// H[16 j ..] = oMi[j] row-major, j < njoints (the number returned; H may be null to ask it).
std::size_t joint_homogeneous(PyObject* data, double* H);

}  // namespace coal_pairs
}  // namespace loadopt
