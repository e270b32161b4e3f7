#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <optional>

#include "advplan/kinematics/inverse_kinematics.hpp"
#include "numpy_io.hpp"

namespace py = pybind11;
using namespace advplan;
using namespace advplan::bindings;

void bind_kinematics(py::module_& m) {
  py::class_<IkSettings>(m, "IkSettings", "Settings of solve_ik; keyword arguments set fields.")
      .def(py::init([](const py::kwargs& kwargs) { return settings_from_kwargs<IkSettings>(kwargs, "IkSettings"); }))
      .def_readwrite("max_iterations", &IkSettings::max_iterations)
      .def_readwrite("attempts", &IkSettings::attempts)
      .def_readwrite("damping", &IkSettings::damping)
      .def_readwrite("position_tolerance", &IkSettings::position_tolerance, "metres")
      .def_readwrite("orientation_tolerance", &IkSettings::orientation_tolerance, "radians")
      .def_readwrite("orientation", &IkSettings::orientation)
      .def_readwrite("seed", &IkSettings::seed);
  py::class_<IkResult>(m, "IkResult")
      .def_readonly("success", &IkResult::success)
      .def_property_readonly("q", [](const IkResult& r) { return r.q; })
      .def_readonly("position_error", &IkResult::position_error)
      .def_readonly("orientation_error", &IkResult::orientation_error)
      .def_readonly("iterations", &IkResult::iterations);
  m.def(
      "solve_ik",
      [](const RobotModel& robot, const std::string& link, const ArrayD& target, const ArrayD& guess,
         const std::optional<IkSettings>& settings, const std::vector<py::object>& locked) {
        std::vector<int> locked_indices;
        for (const auto& joint : locked) locked_indices.push_back(joint_index(robot, joint));
        return solve_ik(robot, robot.link_index(link), as_pose(target, "target"), as_vector(guess, "guess", robot.dof()),
                        settings.value_or(IkSettings()), locked_indices);
      },
      py::arg("robot"), py::arg("link"), py::arg("target"), py::arg("guess"), py::arg("settings") = py::none(),
      py::arg("locked") = std::vector<py::object>{},
      "Damped least-squares IK of `link` to target (4, 4) T_model_target, within the joint limits; `locked` joints "
      "(names or indices) keep their value from `guess`.");
  m.def(
      "sample_goal_set",
      [](const CollisionWorld& world, const std::string& link, const ArrayD& target, const py::object& redundant_joint,
         int samples, const std::optional<IkSettings>& settings) {
        const RobotModel& robot = world.robot();
        return sample_goal_set(world, robot.link_index(link), as_pose(target, "target"), joint_index(robot, redundant_joint),
                               samples, settings.value_or(IkSettings()));
      },
      py::arg("world"), py::arg("link"), py::arg("target"), py::arg("redundant_joint"), py::arg("samples") = 20,
      py::arg("settings") = py::none(),
      "A goal set (K, dof) for a redundant arm: the redundant joint spread over its range, IK for the rest, only valid "
      "solutions kept.");
}
