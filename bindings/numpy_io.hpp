#pragma once
// Python → C++ for the bindings: numpy ↔ Eigen with shape checks that name what was expected (no
// copies for C-contiguous float64 input), joints by name or index, settings from keyword arguments.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "advplan/model/robot_model.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <sstream>
#include <string>

namespace advplan::bindings {

namespace py = pybind11;

/// Every array argument: float64, C order, converted from other real dtypes (ints, float32, lists)
/// without copies where none is needed. Complex input is refused rather than cast (numpy would drop
/// the imaginary part with only a warning: a silently wrong answer).
struct ArrayD : py::array_t<double, py::array::c_style | py::array::forcecast> {
  using Base = py::array_t<double, py::array::c_style | py::array::forcecast>;
  ArrayD() = default;
  explicit ArrayD(Base base) : Base(std::move(base)) {}
};

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

inline std::string shape_string(const py::array& array) {
  std::ostringstream out;
  out << "(";
  for (py::ssize_t i = 0; i < array.ndim(); ++i) out << (i ? ", " : "") << array.shape(i);
  out << (array.ndim() == 1 ? ",)" : ")");
  return out.str();
}

[[noreturn]] inline void shape_error(const std::string& name, const std::string& expected, const py::array& actual) {
  throw py::value_error(name + ": expected shape " + expected + ", got " + shape_string(actual));
}

/// A 1-D array of length n (n < 0: any length) as an Eigen vector view.
inline Eigen::Map<const Eigen::VectorXd> as_vector(const ArrayD& array, const std::string& name, py::ssize_t n) {
  if (array.ndim() != 1 || (n >= 0 && array.shape(0) != n)) {
    shape_error(name, "(" + (n >= 0 ? std::to_string(n) : std::string("n")) + ",)", array);
  }
  return {array.data(), array.shape(0)};
}

/// A 2-D array with `cols` columns (cols < 0: any) as a row-major Eigen view.
inline Eigen::Map<const RowMatrixXd> as_matrix(const ArrayD& array, const std::string& name, py::ssize_t cols) {
  if (array.ndim() != 2 || (cols >= 0 && array.shape(1) != cols)) {
    shape_error(name, "(N, " + (cols >= 0 ? std::to_string(cols) : std::string("m")) + ")", array);
  }
  return {array.data(), array.shape(0), array.shape(1)};
}

/// A 4 × 4 homogeneous transform.
inline Eigen::Isometry3d as_pose(const ArrayD& array, const std::string& name) {
  if (array.ndim() == 1 && array.shape(0) == 3) {  // a position alone: no rotation
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(array.data()[0], array.data()[1], array.data()[2]);
    return T;
  }
  if (array.ndim() != 2 || array.shape(0) != 4 || array.shape(1) != 4) shape_error(name, "(4, 4) or (3,)", array);
  Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> M(array.data());
  if (!M.allFinite()) throw py::value_error(name + ": contains NaN or infinity");
  if (!M.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) throw py::value_error(name + ": last row must be [0, 0, 0, 1]");
  Eigen::Isometry3d T;
  T.matrix() = M;
  return T;
}

inline py::array_t<double> pose_to_numpy(const Eigen::Isometry3d& T) {
  py::array_t<double> out({4, 4});
  Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(out.mutable_data()) = T.matrix();
  return out;
}

/// A chain joint given by name or index.
inline int joint_index(const RobotModel& robot, const py::object& joint) {
  if (py::isinstance<py::str>(joint)) {
    const auto names = robot.joint_names();
    const auto name = joint.cast<std::string>();
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) throw py::value_error("unknown chain joint '" + name + "'");
    return static_cast<int>(it - names.begin());
  }
  return joint.cast<int>();
}

/// Settings structs are made with keyword arguments naming their fields.
template <class Settings>
Settings settings_from_kwargs(const py::kwargs& kwargs, const char* type_name) {
  py::object settings = py::cast(Settings());
  for (const auto& [key, value] : kwargs) {
    if (!py::hasattr(settings, key)) {
      throw py::type_error(std::string(type_name) + ": unknown setting '" + py::str(key).template cast<std::string>() + "'");
    }
    py::setattr(settings, key, value);
  }
  return settings.cast<Settings>();
}

}  // namespace advplan::bindings

namespace pybind11::detail {

template <>
struct type_caster<advplan::bindings::ArrayD> {
  using Base = advplan::bindings::ArrayD::Base;
  PYBIND11_TYPE_CASTER(advplan::bindings::ArrayD, make_caster<Base>::name);

  bool load(handle source, bool convert) {
    if (!convert && !Base::check_(source)) return false;
    const array any = array::ensure(source);
    if (!any) {
      PyErr_Clear();
      return false;
    }
    if (any.dtype().kind() == 'c') {
      throw type_error("expected real numbers, got an array of " + std::string(str(any.dtype())) +
                       " (advplan takes float64; a cast would drop the imaginary part)");
    }
    Base converted = Base::ensure(any);
    if (!converted) {
      PyErr_Clear();
      return false;
    }
    value = advplan::bindings::ArrayD(std::move(converted));
    return true;
  }

  static handle cast(const advplan::bindings::ArrayD& source, return_value_policy, handle) { return source.inc_ref(); }
};

}  // namespace pybind11::detail
