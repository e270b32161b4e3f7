#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "advplan/model/robot_model.hpp"
#include "numpy_io.hpp"

namespace py = pybind11;
using namespace advplan;
using namespace advplan::bindings;

namespace {

RobotLoadOptions make_options(const std::string& base_link, const std::string& tip_link, const std::string& group,
                              const std::string& srdf, const std::string& srdf_xml,
                              const std::map<std::string, std::string>& package_map, const std::string& base_directory) {
  RobotLoadOptions options;
  options.base_link = base_link;
  options.tip_link = tip_link;
  options.group = group;
  options.srdf_path = srdf;
  options.srdf_xml = srdf_xml;
  options.package_map = package_map;
  options.base_directory = base_directory;
  return options;
}

int resolve_link(const RobotModel& robot, const std::string& name) { return robot.link_index(name); }

py::array_t<double> forward_kinematics(const RobotModel& robot, const ArrayD& q) {
  const py::ssize_t dof = robot.dof(), n_links = robot.num_links();
  if (q.ndim() == 1) {
    const auto config = as_vector(q, "q", dof);
    FkWorkspace ws = robot.make_workspace();
    robot.forward_kinematics(config, ws);
    py::array_t<double> out({n_links, py::ssize_t{4}, py::ssize_t{4}});
    double* data = out.mutable_data();
    for (py::ssize_t l = 0; l < n_links; ++l) {
      Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(data + 16 * l) = ws.T_model_link[l].matrix();
    }
    return out;
  }
  if (q.ndim() != 2) shape_error("q", "(" + std::to_string(dof) + ",) or (N, " + std::to_string(dof) + ")", q);
  const auto configs = as_matrix(q, "q", dof);
  const py::ssize_t n = configs.rows();
  py::array_t<double> out({n, n_links, py::ssize_t{4}, py::ssize_t{4}});
  double* data = out.mutable_data();
  {
    py::gil_scoped_release release;
    FkWorkspace ws = robot.make_workspace();
    for (py::ssize_t i = 0; i < n; ++i) {
      try {
        robot.forward_kinematics(configs.row(i).transpose(), ws);
      } catch (const std::invalid_argument& error) {
        throw std::invalid_argument("q row " + std::to_string(i) + ": " + error.what());
      }
      for (py::ssize_t l = 0; l < n_links; ++l) {
        Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(data + 16 * (i * n_links + l)) =
            ws.T_model_link[l].matrix();
      }
    }
  }
  return out;
}

py::array_t<double> link_positions(const RobotModel& robot, const ArrayD& q, const std::vector<std::string>& links) {
  std::vector<int> indices;
  for (const auto& name : links) indices.push_back(robot.link_index(name));
  const py::ssize_t dof = robot.dof(), k = static_cast<py::ssize_t>(indices.size());
  const bool single = q.ndim() == 1;
  if (!single && q.ndim() != 2) shape_error("q", "(" + std::to_string(dof) + ",) or (N, " + std::to_string(dof) + ")", q);
  const Eigen::Map<const RowMatrixXd> configs =
      single ? Eigen::Map<const RowMatrixXd>(as_vector(q, "q", dof).data(), 1, dof) : as_matrix(q, "q", dof);
  const py::ssize_t n = configs.rows();
  py::array_t<double> out = single ? py::array_t<double>({k, py::ssize_t{3}}) : py::array_t<double>({n, k, py::ssize_t{3}});
  double* data = out.mutable_data();
  {
    py::gil_scoped_release release;
    FkWorkspace ws = robot.make_workspace();
    for (py::ssize_t i = 0; i < n; ++i) {
      try {
        robot.forward_kinematics(configs.row(i).transpose(), ws);
      } catch (const std::invalid_argument& error) {
        throw std::invalid_argument("q row " + std::to_string(i) + ": " + error.what());
      }
      for (py::ssize_t j = 0; j < k; ++j) {
        Eigen::Map<Eigen::Vector3d>(data + 3 * (i * k + j)) = ws.T_model_link[indices[j]].translation();
      }
    }
  }
  return out;
}

}  // namespace

void bind_model(py::module_& m) {
  py::class_<RobotModel, std::shared_ptr<RobotModel>>(m, "RobotModel", R"doc(
A robot read from URDF, with one chain of joints (base link → tip link) as its configuration space.

All poses are in the model frame, the frame of the URDF's root link; lengths in metres, angles in
radians. Joints outside the chain are held at 0 clamped into their limits. Immutable and safe to
share between threads.
)doc")
      .def_static(
          "from_urdf_file",
          [](const std::string& path, const std::string& base_link, const std::string& tip_link, const std::string& group,
             const std::string& srdf, const std::map<std::string, std::string>& package_map,
             const std::string& base_directory) {
            return std::make_shared<RobotModel>(RobotModel::from_urdf_file(
                path, make_options(base_link, tip_link, group, srdf, "", package_map, base_directory)));
          },
          py::arg("path"), py::kw_only(), py::arg("base_link") = "", py::arg("tip_link") = "", py::arg("group") = "",
          py::arg("srdf") = "", py::arg("package_map") = std::map<std::string, std::string>{},
          py::arg("base_directory") = "",
          R"doc(Load a URDF file.

base_link, tip_link: the chain (default: the root, and the single leaf below it).
group: an SRDF group that is a chain; overrides base_link/tip_link. Needs `srdf`.
srdf: path of an SRDF file (disabled collision pairs, groups).
package_map: maps a `package://` prefix to a folder, e.g.
    {"example-robot-data/robots/panda_description": "/data/robots/panda"}; the longest matching prefix wins.
base_directory: folder for relative mesh paths (default: the URDF's folder).)doc")
      .def_static(
          "from_urdf_string",
          [](const std::string& xml, const std::string& base_link, const std::string& tip_link, const std::string& group,
             const std::string& srdf_xml, const std::map<std::string, std::string>& package_map,
             const std::string& base_directory) {
            return std::make_shared<RobotModel>(RobotModel::from_urdf_string(
                xml, make_options(base_link, tip_link, group, "", srdf_xml, package_map, base_directory)));
          },
          py::arg("xml"), py::kw_only(), py::arg("base_link") = "", py::arg("tip_link") = "", py::arg("group") = "",
          py::arg("srdf_xml") = "", py::arg("package_map") = std::map<std::string, std::string>{},
          py::arg("base_directory") = "",
          "Load a URDF from its XML text; as from_urdf_file, with the SRDF as text (srdf_xml).")
      .def_property_readonly("name", &RobotModel::name)
      .def_property_readonly("dof", &RobotModel::dof, "Number of joints in the chain.")
      .def_property_readonly("joint_names", &RobotModel::joint_names, "The chain's joints, in configuration order.")
      .def_property_readonly("link_names", &RobotModel::link_names,
                             "Every link, in the order of forward_kinematics' output (parents first).")
      .def_property_readonly("lower_limits", &RobotModel::lower_limits, "(dof,) lower joint limits, rad or m.")
      .def_property_readonly("upper_limits", &RobotModel::upper_limits, "(dof,) upper joint limits, rad or m.")
      .def_property_readonly("base_link", &RobotModel::base_link)
      .def_property_readonly("tip_link", &RobotModel::tip_link)
      .def_property_readonly(
          "disabled_collision_pairs",
          [](const RobotModel& robot) {
            std::vector<std::pair<std::string, std::string>> pairs;
            for (const auto& [a, b] : robot.disabled_collision_pairs()) pairs.emplace_back(robot.links()[a].name, robot.links()[b].name);
            return pairs;
          },
          "Link pairs the SRDF excludes from self-collision checking.")
      .def_property_readonly(
          "collision_geometry",
          [](const RobotModel& robot) {
            // A plain list, cast per element when called: Shape is bound in the collision module,
            // after this one, so a typed signature would name a C++ type.
            py::list elements;
            for (const Link& link : robot.links()) {
              for (const CollisionElement& e : link.collision) {
                elements.append(py::make_tuple(link.name, py::cast(e.shape), pose_to_numpy(e.T_link_shape)));
              }
            }
            return elements;
          },
          "Every collision element: (link name, Shape, T_link_shape (4, 4)), links in link_names order.")
      .def_property_readonly("group_chains", &RobotModel::group_chains,
                             "SRDF groups that form a chain: name → (base link, tip link).")
      .def("link_index", &RobotModel::link_index, py::arg("link"), "Position of a link in link_names.")
      .def(
          "within_limits",
          [](const RobotModel& robot, const ArrayD& q) { return robot.within_limits(as_vector(q, "q", robot.dof())); },
          py::arg("q"), "True when q (dof,) lies within the joint limits, bounds included.")
      .def("forward_kinematics", &forward_kinematics, py::arg("q"),
           R"doc(Poses of every link in the model frame.

q: (dof,) → (num_links, 4, 4), or (N, dof) → (N, num_links, 4, 4); homogeneous transforms
T_model_link, in the order of link_names.)doc")
      .def(
          "link_pose",
          [](const RobotModel& robot, const ArrayD& q, const std::string& link) {
            return pose_to_numpy(robot.link_pose(as_vector(q, "q", robot.dof()), resolve_link(robot, link)));
          },
          py::arg("q"), py::arg("link"), "T_model_link (4, 4) of one link for q (dof,).")
      .def("link_positions", &link_positions, py::arg("q"), py::arg("links"),
           "Origins of the given links in the model frame, metres: q (dof,) → (len(links), 3); (N, dof) → (N, len(links), 3).")
      .def(
          "jacobian",
          [](const RobotModel& robot, const ArrayD& q, const std::string& link, const std::optional<ArrayD>& point) {
            const Eigen::Vector3d p = point ? Eigen::Vector3d(as_vector(*point, "point", 3)) : Eigen::Vector3d::Zero();
            return Eigen::MatrixXd(robot.jacobian(as_vector(q, "q", robot.dof()), resolve_link(robot, link), p));
          },
          py::arg("q"), py::arg("link"), py::arg("point") = py::none(),
          R"doc(Geometric Jacobian (6, dof) of a point fixed in `link` (point (3,) in the link frame, default its origin).

Rows 0–2: the point's linear velocity in the model frame (m per rad or m); rows 3–5: the link's angular
velocity (rad per rad or m).)doc")
      .def("__repr__", [](const RobotModel& robot) {
        return "<RobotModel '" + robot.name() + "': " + std::to_string(robot.dof()) + " dof, " + robot.base_link() + " → " +
               robot.tip_link() + ", " + std::to_string(robot.num_links()) + " links>";
      });
}
