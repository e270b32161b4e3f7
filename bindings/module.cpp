#include <pybind11/pybind11.h>

#include "advplan/error.hpp"

namespace py = pybind11;

void bind_model(py::module_& m);
void bind_collision(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "advplan's C++ engine. Use the `advplan` package, which re-exports what is public.";
  m.attr("__version__") = ADVPLAN_VERSION;
  auto error = py::register_exception<advplan::Error>(m, "Error", PyExc_RuntimeError);
  py::register_exception<advplan::FileNotFound>(m, "FileNotFound", error.ptr());
  auto model = m.def_submodule("model", "Robots from URDF: kinematic chains, forward kinematics, Jacobians.");
  bind_model(model);
  auto collision = m.def_submodule("collision", "Collision checking over FCL: obstacles, validity, clearance.");
  bind_collision(collision);
}
