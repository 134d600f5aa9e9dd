// coal's distance and collision queries of a PairSet's pairs, one call per iterate instead of a
// Python loop of ~4 boost.python calls per pair (PairSet.distances / collides / closest in
// loadopt_ros/collision/distances.py; the Python loops stay as the fallback).
//
// The GeometryModel and GeometryData are the pin wheel's own objects: boost::python::extract
// finds the C++ object inside the Python one through the converter registry of the
// libboost_python the wheel's bindings registered their classes in (the same shared library,
// so one registry per process; GCC's boost.python compares type names, not type_info
// addresses). The pair queries are pinocchio's own inline computeDistance / computeCollision
// (pinocchio/src/collision/*.hxx, the functions the Python bindings call) over coal's functors
// in libcoal: the same code on the same state, so the same bits as the Python calls
// (test/test_collision_coal_native.py). The compile definitions that shape GeometryData are
// those of the wheel's pinocchio_collision target (CMakeLists.txt).
#include <boost/python.hpp>

#include <pinocchio/algorithm/geometry.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/collision/collision.hpp>
#include <pinocchio/collision/distance.hpp>

#include <limits>
#include <stdexcept>
#include <string>

#include "collision_coal.hpp"

namespace loadopt {
namespace coal_pairs {
namespace {

template <class T>
T& wrapped(PyObject* obj, const char* what) {
  boost::python::extract<T&> ex(obj);
  if (!ex.check()) {
    throw std::invalid_argument(std::string("expected a pinocchio.") + what + ", got " +
                                Py_TYPE(obj)->tp_name);
  }
  return ex();
}

struct Geometry {
  const pinocchio::GeometryModel& model;
  pinocchio::GeometryData& data;
};

Geometry geometry(PyObject* geom, PyObject* gdata) {
  Geometry g{wrapped<pinocchio::GeometryModel>(geom, "GeometryModel"),
             wrapped<pinocchio::GeometryData>(gdata, "GeometryData")};
  if (g.data.distanceResults.size() != g.model.collisionPairs.size() ||
      g.data.collisionRequests.size() != g.model.collisionPairs.size()) {
    throw std::invalid_argument("the GeometryData has " +
                                std::to_string(g.data.distanceResults.size()) +
                                " pairs, its GeometryModel " +
                                std::to_string(g.model.collisionPairs.size()));
  }
  return g;
}

pinocchio::PairIndex pair_index(const Geometry& g, long long k) {
  if (k < 0 || static_cast<std::size_t>(k) >= g.model.collisionPairs.size()) {
    throw std::invalid_argument("pair index " + std::to_string(k) + " is not in [0, " +
                                std::to_string(g.model.collisionPairs.size()) + ")");
  }
  return static_cast<pinocchio::PairIndex>(k);
}

}  // namespace

void distances(PyObject* geom, PyObject* gdata, const long long* idx, std::size_t n, double* d,
               double* W) {
  const Geometry g = geometry(geom, gdata);
  for (std::size_t i = 0; i < n; ++i) {
    const coal::DistanceResult& r =
        pinocchio::computeDistance(g.model, g.data, pair_index(g, idx[i]));
    d[i] = r.min_distance;
    double* w = W + 9 * i;
    for (int c = 0; c < 3; ++c) {
      w[c] = r.normal[c];
      w[3 + c] = r.nearest_points[1][c];
      w[6 + c] = r.nearest_points[0][c];
    }
  }
}

long long first_collision(PyObject* geom, PyObject* gdata, const long long* order,
                          std::size_t n) {
  const Geometry g = geometry(geom, gdata);
  for (std::size_t i = 0; i < n; ++i) {
    if (pinocchio::computeCollision(g.model, g.data, pair_index(g, order[i]))) {
      return static_cast<long long>(i);
    }
  }
  return -1;
}

long long closest(PyObject* geom, PyObject* gdata, const long long* order, std::size_t n,
                  const double* bound, std::size_t nbound, double* best) {
  const Geometry g = geometry(geom, gdata);
  if (nbound != g.model.collisionPairs.size()) {
    throw std::invalid_argument("closest: " + std::to_string(nbound) + " bounds for " +
                                std::to_string(g.model.collisionPairs.size()) + " pairs");
  }
  *best = std::numeric_limits<double>::infinity();
  long long best_k = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const pinocchio::PairIndex k = pair_index(g, order[i]);
    if (bound[k] >= *best) break;
    const double dk = pinocchio::computeDistance(g.model, g.data, k).min_distance;
    if (dk < *best) {
      *best = dk;
      best_k = static_cast<long long>(k);
    }
  }
  return best_k;
}

void place(PyObject* model, PyObject* data, PyObject* geom, PyObject* gdata, const double* q,
           std::size_t nq) {
  const pinocchio::Model& m = wrapped<pinocchio::Model>(model, "Model");
  pinocchio::Data& d = wrapped<pinocchio::Data>(data, "Data");
  const Geometry g = geometry(geom, gdata);
  if (nq != static_cast<std::size_t>(m.nq) || d.oMi.size() != static_cast<std::size_t>(m.njoints)) {
    throw std::invalid_argument("place: q has " + std::to_string(nq) + " coordinates for nq " +
                                std::to_string(m.nq) + " (or the Data is not the Model's)");
  }
  const Eigen::VectorXd qv = Eigen::Map<const Eigen::VectorXd>(q, m.nq);
  pinocchio::forwardKinematics(m, d, qv);
  pinocchio::updateGeometryPlacements(m, d, g.model, g.data);
}

std::size_t joint_homogeneous(PyObject* data, double* H) {
  const pinocchio::Data& d = wrapped<pinocchio::Data>(data, "Data");
  const std::size_t n = d.oMi.size();
  if (H == nullptr) return n;
  for (std::size_t j = 0; j < n; ++j) {
    const pinocchio::SE3& M = d.oMi[j];
    double* h = H + 16 * j;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) h[4 * r + c] = M.rotation()(r, c);
      h[4 * r + 3] = M.translation()[r];
    }
    h[12] = h[13] = h[14] = 0.0;
    h[15] = 1.0;
  }
  return n;
}

}  // namespace coal_pairs
}  // namespace loadopt
