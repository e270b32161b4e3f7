#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "advplan/collision/collision_world.hpp"
#include "numpy_io.hpp"

namespace py = pybind11;
using namespace advplan;
using namespace advplan::bindings;

namespace {

Shape mesh_from_arrays(const ArrayD& vertices, const py::array_t<int, py::array::c_style | py::array::forcecast>& triangles) {
  const auto V = as_matrix(vertices, "vertices", 3);
  if (triangles.ndim() != 2 || triangles.shape(1) != 3) shape_error("triangles", "(M, 3)", triangles);
  auto mesh = std::make_shared<TriangleMesh>();
  mesh->vertices = V;
  mesh->triangles = Eigen::Map<const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(triangles.data(), triangles.shape(0), 3);
  return Shape::from_mesh(std::move(mesh));
}

/// proven_free / proven_colliding: a verdict of the batch culls on each row of q (N, dof).
template <void (CollisionWorld::*verdict)(const Eigen::Ref<const Eigen::MatrixXd>&, bool*) const>
py::array_t<bool> settled_rows(const CollisionWorld& w, const ArrayD& q) {
  const py::ssize_t dof = w.robot().dof();
  if (q.ndim() != 2) shape_error("q", "(N, " + std::to_string(dof) + ")", q);
  const auto configs = as_matrix(q, "q", dof);
  py::array_t<bool> out(configs.rows());
  bool* data = out.mutable_data();
  {
    py::gil_scoped_release release;
    (w.*verdict)(configs, data);
  }
  return out;
}

}  // namespace

void bind_collision(py::module_& m) {
  py::class_<Shape>(m, "Shape", R"doc(
A collision shape centred on its frame's origin; cylinders and capsules run along the frame's z axis.
Make one with Shape.sphere, .box, .cylinder, .capsule, .mesh or .mesh_file. Metres.
)doc")
      .def_static("sphere", &Shape::sphere, py::arg("radius"))
      .def_static("box", &Shape::box, py::arg("x"), py::arg("y"), py::arg("z"), "A box with full side lengths x, y, z.")
      .def_static("cylinder", &Shape::cylinder, py::arg("radius"), py::arg("length"))
      .def_static("capsule", &Shape::capsule, py::arg("radius"), py::arg("length"),
                  "A cylinder of `length` capped by hemispheres of `radius`.")
      .def_static("mesh", &mesh_from_arrays, py::arg("vertices"), py::arg("triangles"),
                  "A triangle mesh: vertices (V, 3) in metres, triangles (M, 3) vertex indices.")
      .def_static(
          "mesh_file",
          [](const std::string& path, const std::optional<ArrayD>& scale) {
            const Eigen::Vector3d s = scale ? Eigen::Vector3d(as_vector(*scale, "scale", 3)) : Eigen::Vector3d::Ones();
            return Shape::from_mesh(load_mesh(path, s));
          },
          py::arg("path"), py::arg("scale") = py::none(), "A mesh read from a file (STL, OBJ, DAE, … via assimp).")
      .def_property_readonly("type", [](const Shape& shape) { return std::string(to_string(shape.type)); })
      .def_property_readonly("size", [](const Shape& shape) { return Eigen::Vector3d(shape.size); },
                             "sphere: (r, 0, 0); box: (x, y, z); cylinder, capsule: (r, length, 0); mesh: 0.")
      .def_property_readonly(
          "vertices",
          [](const Shape& shape) { return shape.mesh ? RowMatrixXd(shape.mesh->vertices) : RowMatrixXd(0, 3); },
          "(V, 3) mesh vertices in the shape frame, metres; empty for primitives.")
      .def_property_readonly(
          "triangles",
          [](const Shape& shape) {
            using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
            return shape.mesh ? Triangles(shape.mesh->triangles) : Triangles(0, 3);
          },
          "(M, 3) vertex indices of the mesh's triangles; empty for primitives.")
      .def("__repr__", [](const Shape& shape) {
        return "<Shape " + std::string(to_string(shape.type)) +
               (shape.type == ShapeType::Mesh ? " (" + std::to_string(shape.mesh->triangles.rows()) + " triangles)" : "") + ">";
      });

  py::class_<CollisionReport>(m, "CollisionReport", "Everything one configuration touches, by name.")
      .def_readonly("within_limits", &CollisionReport::within_limits)
      .def_readonly("robot_obstacle", &CollisionReport::robot_obstacle, "(link, obstacle) pairs in contact.")
      .def_readonly("self", &CollisionReport::self, "(link, link) pairs in contact.")
      .def_property_readonly("valid", &CollisionReport::valid)
      .def("__repr__", [](const CollisionReport& r) {
        return "<CollisionReport valid=" + std::string(r.valid() ? "True" : "False") + ", " +
               std::to_string(r.robot_obstacle.size()) + " obstacle and " + std::to_string(r.self.size()) + " self contacts>";
      });

  py::class_<ClearanceResult>(m, "Clearance", "The smallest robot–obstacle distance and who is closest.")
      .def_readonly("distance", &ClearanceResult::distance, "Metres; 0 when in contact; inf without obstacles.")
      .def_readonly("link", &ClearanceResult::link)
      .def_readonly("obstacle", &ClearanceResult::obstacle)
      .def("__repr__", [](const ClearanceResult& c) {
        return "<Clearance " + std::to_string(c.distance) + " m, link '" + c.link + "' to '" + c.obstacle + "'>";
      });

  py::class_<CollisionWorld, std::shared_ptr<CollisionWorld>>(m, "CollisionWorld", R"doc(
A robot's collision geometry (from its URDF) among named obstacles, checked with FCL.

The world frame is the robot's model frame. A configuration is valid when it is within the joint
limits, touches no obstacle and, with self_collision, no other link (adjacent, rigidly attached and
SRDF-disabled pairs are skipped).

bounding_volumes (default True): pairs of shapes that a capsule around each (the box itself for box
obstacles) shows to be apart are ruled out before FCL sees them, which gives the same answers
several times faster; False sends every pair through FCL's broadphase (the reference).
)doc")
      .def(py::init([](std::shared_ptr<RobotModel> robot, bool self_collision, bool bounding_volumes) {
             CollisionSettings settings;
             settings.self_collision = self_collision;
             settings.bounding_volumes = bounding_volumes;
             return std::make_shared<CollisionWorld>(std::move(robot), settings);
           }),
           py::arg("robot"), py::kw_only(), py::arg("self_collision") = true, py::arg("bounding_volumes") = true)
      .def_property_readonly("robot", [](const CollisionWorld& w) { return std::const_pointer_cast<RobotModel>(w.robot_ptr()); })
      .def_property_readonly("self_collision", [](const CollisionWorld& w) { return w.settings().self_collision; })
      .def_property_readonly("bounding_volumes", [](const CollisionWorld& w) { return w.settings().bounding_volumes; })
      .def(
          "add_obstacle",
          [](CollisionWorld& w, const std::string& name, const Shape& shape, const ArrayD& pose) {
            w.add_obstacle(name, shape, as_pose(pose, "pose"));
          },
          py::arg("name"), py::arg("shape"), py::arg("pose"),
          "Add an obstacle at pose T_world_obstacle: (4, 4), or a position (3,) without rotation.")
      .def(
          "move_obstacle",
          [](CollisionWorld& w, const std::string& name, const ArrayD& pose) { w.move_obstacle(name, as_pose(pose, "pose")); },
          py::arg("name"), py::arg("pose"))
      .def("remove_obstacle", &CollisionWorld::remove_obstacle, py::arg("name"))
      .def_property_readonly("obstacle_names", &CollisionWorld::obstacle_names)
      .def("__contains__", &CollisionWorld::has_obstacle, py::arg("name"))
      .def(
          "obstacle_pose", [](const CollisionWorld& w, const std::string& name) { return pose_to_numpy(w.obstacle_pose(name)); },
          py::arg("name"), "T_world_obstacle (4, 4).")
      .def("obstacle_shape", &CollisionWorld::obstacle_shape, py::arg("name"))
      .def_property_readonly(
          "self_collision_pairs",
          [](const CollisionWorld& w) {
            std::vector<std::pair<std::string, std::string>> pairs;
            for (const auto& [a, b] : w.self_collision_link_pairs()) pairs.emplace_back(w.robot().links()[a].name, w.robot().links()[b].name);
            return pairs;
          },
          "The link pairs checked for self-collision.")
      .def(
          "is_valid",
          [](const CollisionWorld& w, const ArrayD& q) -> py::object {
            const py::ssize_t dof = w.robot().dof();
            if (q.ndim() == 1) return py::bool_(w.is_valid(as_vector(q, "q", dof)));
            if (q.ndim() != 2) shape_error("q", "(" + std::to_string(dof) + ",) or (N, " + std::to_string(dof) + ")", q);
            const auto configs = as_matrix(q, "q", dof);
            py::array_t<bool> out(configs.rows());
            bool* data = out.mutable_data();
            {
              py::gil_scoped_release release;
              w.is_valid_batch(configs, data);
            }
            return std::move(out);
          },
          py::arg("q"),
          "Validity of q (dof,) → bool, or of each row of q (N, dof) → (N,) bool array.")
      .def("proven_free", settled_rows<&CollisionWorld::proven_free_batch>, py::arg("q"),
           R"doc(What the bounding volumes alone prove of each row of q (N, dof), within the limits: True,
free; False proves nothing. Several rows at a time in SIMD lanes — the fast path of is_valid and
of motion checks, which send the rows it leaves to their one-state check.)doc")
      .def("proven_colliding", settled_rows<&CollisionWorld::proven_colliding_batch>, py::arg("q"),
           R"doc(The same culls' other verdict on each row of q (N, dof), within the limits: True, in
collision (a capsule inside one of the robot's shapes reaches 0.1 mm into an obstacle, a contact
FCL reports too); False proves nothing.)doc")
      .def_static("available_batch_kernels", &CollisionWorld::available_batch_kernels,
                  "The SIMD variants of the batch culls (proven_free, proven_colliding) this CPU runs, fastest first.")
      .def("use_batch_kernel", &CollisionWorld::use_batch_kernel, py::arg("name"),
           "Use the named variant of the batch culls (default: the fastest); not while queries run.")
      .def(
          "is_motion_valid",
          [](const CollisionWorld& w, const ArrayD& a, const ArrayD& b, double resolution) {
            const py::ssize_t dof = w.robot().dof();
            const auto qa = as_vector(a, "a", dof);
            const auto qb = as_vector(b, "b", dof);
            py::gil_scoped_release release;
            return w.is_motion_valid(qa, qb, resolution);
          },
          py::arg("a"), py::arg("b"), py::arg("resolution"),
          R"doc(Validity of the straight joint-space motion a → b (both (dof,)).

States are checked at most `resolution` apart in the Euclidean joint-space norm (rad; m for
prismatic joints), both ends included.)doc")
      .def(
          "report", [](const CollisionWorld& w, const ArrayD& q) { return w.report(as_vector(q, "q", w.robot().dof())); },
          py::arg("q"), "Every contact of q (dof,), by name.")
      .def(
          "clearance", [](const CollisionWorld& w, const ArrayD& q) { return w.clearance(as_vector(q, "q", w.robot().dof())); },
          py::arg("q"), "Smallest distance from the robot at q (dof,) to an obstacle.")
      .def("__repr__", [](const CollisionWorld& w) {
        return "<CollisionWorld '" + w.robot().name() + "', " + std::to_string(w.obstacle_names().size()) + " obstacles, " +
               std::to_string(w.self_collision_link_pairs().size()) + " self-collision pairs>";
      });
}
