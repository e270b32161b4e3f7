#include <pybind11/pybind11.h>

#include "advplan/error.hpp"
#include "advplan/limits.hpp"

namespace py = pybind11;

void bind_model(py::module_& m);
void bind_collision(py::module_& m);
void bind_kinematics(py::module_& m);
void bind_planning(py::module_& m);
void bind_motion(py::module_& m);
void bind_nn(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "advplan's C++ engine. Use the `advplan` package, which re-exports what is public.";
  m.attr("__version__") = ADVPLAN_VERSION;
  auto error = py::register_exception<advplan::Error>(m, "Error", PyExc_RuntimeError);
  // Both an advplan.Error and a FileNotFoundError, so either except clause catches it.
  static const py::tuple file_not_found_bases = py::make_tuple(error, py::handle(PyExc_FileNotFoundError));
  py::register_exception<advplan::FileNotFound>(m, "FileNotFound", file_not_found_bases);
  namespace limits = advplan::limits;
  py::dict file_limits;  // what the C++ readers accept from a file (advplan/limits.hpp)
  file_limits["description_bytes"] = limits::kDescriptionBytes;
  file_limits["xml_depth"] = limits::kXmlDepth;
  file_limits["urdf_links"] = limits::kLinks;
  file_limits["srdf_pairs"] = limits::kSrdfPairs;
  file_limits["mesh_bytes"] = limits::kMeshBytes;
  file_limits["mesh_vertices"] = limits::kMeshVertices;
  file_limits["mesh_triangles"] = limits::kMeshTriangles;
  file_limits["mesh_node_depth"] = limits::kMeshNodeDepth;
  file_limits["weight_bytes"] = limits::kWeightBytes;
  m.attr("LIMITS") = file_limits;
  auto model = m.def_submodule("model", "Robots from URDF: kinematic chains, forward kinematics, Jacobians.");
  bind_model(model);
  auto collision = m.def_submodule("collision", "Collision checking over FCL: obstacles, validity, clearance.");
  bind_collision(collision);
  auto motion = m.def_submodule("motion", "The motion representation r (MotionEncoder).");
  bind_motion(motion);
  auto nn = m.def_submodule("nn", "C++ inference of the exported discriminator.");
  bind_nn(nn);
  auto kinematics = m.def_submodule("kinematics", "Inverse kinematics and IK goal sets for redundant arms.");
  bind_kinematics(kinematics);
  auto planning = m.def_submodule("planning", "RRT* for path-dependent costs, costs, the OMPL baselines.");
  bind_planning(planning);
}
