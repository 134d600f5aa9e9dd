// The gradient rows, sphere bounds and motion bound of collision_rows.cpp, for the one-call
// distance steps of collision_coal_bind.cpp (PairQueries); the Python side is PairSet.
#pragma once

#include <pybind11/numpy.h>

namespace loadopt {
namespace rows {
using Array = pybind11::array_t<double, pybind11::array::c_style | pybind11::array::forcecast>;
using Index = pybind11::array_t<long long, pybind11::array::c_style | pybind11::array::forcecast>;
}  // namespace rows

pybind11::array_t<double> pair_rows(const rows::Array& W, const rows::Array& Jw,
                                    const rows::Array& S1, const rows::Array& S2,
                                    const rows::Index& idx);
pybind11::array_t<double> sphere_bounds(const rows::Array& H, const rows::Index& joint,
                                        const rows::Array& centres, const rows::Index& I,
                                        const rows::Index& J, const rows::Array& rr,
                                        const rows::Index& pk, const rows::Index& pplane,
                                        const rows::Index& pother, const rows::Array& pn,
                                        const rows::Array& ph, const rows::Array& rother);
pybind11::array_t<long long> near_pairs(pybind11::array d_in, const rows::Array& thr,
                                        const rows::Array& L, const rows::Array& q,
                                        const rows::Array& Qref, const rows::Array& dref);
void keep_far(const rows::Index& near, const rows::Array& d, const rows::Array& thr,
              const rows::Array& usable, const rows::Array& q, pybind11::array Qref_in,
              pybind11::array dref_in);

}  // namespace loadopt
