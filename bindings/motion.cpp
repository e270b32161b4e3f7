#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "advplan/motion/motion_encoder.hpp"
#include "numpy_io.hpp"

#include <optional>

namespace py = pybind11;
using namespace advplan;
using namespace advplan::bindings;

namespace {

/// Key points as (n, m, 3) or (n, 3m) → (n, 3m).
RowMatrixXd as_key_points(const MotionEncoder& encoder, const ArrayD& points) {
  const py::ssize_t m = encoder.num_key_points();
  if (points.ndim() == 3) {
    if (points.shape(1) != m || points.shape(2) != 3) shape_error("points", "(n, " + std::to_string(m) + ", 3)", points);
    return Eigen::Map<const RowMatrixXd>(points.data(), points.shape(0), 3 * m);
  }
  return RowMatrixXd(as_matrix(points, "points", 3 * m));
}

py::array_t<double> to_3d(const RowMatrixXd& encodings, py::ssize_t count, py::ssize_t rows, py::ssize_t cols) {
  py::array_t<double> out({count, rows, cols});
  std::copy(encodings.data(), encodings.data() + count * rows * cols, out.mutable_data());
  return out;
}

/// Encodings of the prefixes of a key-point path that end at the given rows (default: every row
/// from the second on, i.e. prefixes of 2 … n states): (count, samples, width).
py::array_t<double> prefix_encodings(const MotionEncoder& encoder, const RowMatrixXd& points, std::vector<int> ends = {}) {
  if (points.rows() < 2) throw py::value_error("a motion needs at least 2 states, got " + std::to_string(points.rows()));
  if (!points.allFinite()) throw py::value_error("key points contain NaN or infinity");
  if (ends.empty()) {
    for (Eigen::Index j = 1; j < points.rows(); ++j) ends.push_back(static_cast<int>(j));
  }
  const py::ssize_t count = static_cast<py::ssize_t>(ends.size()), k = encoder.samples(), w = encoder.width();
  py::array_t<double> out({count, k, w});
  double* data = out.mutable_data();
  py::gil_scoped_release release;
  PrefixScratch scratch;  // the call's buffers, shared by its prefixes and freed with it
  for (py::ssize_t i = 0; i < count; ++i) encoder.encode_key_points(points.data(), ends[i] + 1, data + i * k * w, scratch);
  return out;
}

MotionEncoder::Normalisation parse(const std::string& name) {
  try {
    return MotionEncoder::parse_normalisation(name);
  } catch (const std::invalid_argument& error) {
    throw py::value_error(std::string("MotionEncoder: ") + error.what());
  }
}

}  // namespace

void bind_motion(py::module_& m) {
  py::class_<MotionEncoder, std::shared_ptr<MotionEncoder>>(m, "MotionEncoder", R"doc(
The motion representation r: each state of a key-point path becomes the unit directions of its
consecutive key-point segments; that direction path is resampled to `samples` states equally spaced
in its own arc length (one rule for demonstrations and planner paths; blind to segment lengths) and
re-normalised → (samples, 3 (m − 1)). Fewer than two states is an error; a motion whose directions
never change gives `samples` copies of its first state; a zero-length segment gets the zero vector.
)doc")
      .def(py::init([](std::shared_ptr<RobotModel> robot, const std::vector<std::string>& key_links, int samples,
                       const std::string& normalisation, double edge_step) {
             try {
               return std::make_shared<MotionEncoder>(std::move(robot), key_links, samples, parse(normalisation), edge_step);
             } catch (const std::invalid_argument& error) {
               throw py::value_error(error.what());
             }
           }),
           py::arg("robot"), py::arg("key_links") = std::vector<std::string>{"shoulder", "elbow", "hand"},
           py::arg("samples") = 30, py::arg("normalisation") = "none", py::arg("edge_step") = 0.0,
           "An encoder for a robot's joint-space paths; key points are the key links' origins. normalisation:\n"
           "'none', or 'mean_direction' (each motion rotated about its base so that its mean hand direction lies on +Z).\n"
           "edge_step (rad): > 0 draws every edge of a path in pieces no longer than it before encoding, so r sees the\n"
           "motion the arm makes between states (the planner's prefixes are drawn alike); 0 encodes the states as given.")
      .def_static(
          "for_key_points",
          [](int num_key_points, int samples, const std::string& normalisation) {
            return std::make_shared<MotionEncoder>(num_key_points, samples, parse(normalisation));
          },
          py::arg("num_key_points") = 3, py::arg("samples") = 30, py::arg("normalisation") = "none",
          "An encoder for key-point paths given directly (motion capture).")
      .def(
          "with_goal",
          [](const MotionEncoder& e, const ArrayD& goal) {
            try {
              return std::shared_ptr<MotionEncoder>(e.with_goal(as_vector(goal, "goal", 3)));
            } catch (const std::invalid_argument& error) {
              throw py::value_error(error.what());
            }
          },
          py::arg("goal"),
          "This encoder, also seeing where the motion goes: goal (3,), model frame (e.g. the hand at the query's goal), is\n"
          "appended to every state's key points, so r gains the unit direction from the last key point to it; key_links\n"
          "end in 'goal'. For behaviour relative to the goal (approach it from above) that directions alone cannot show.")
      .def_property_readonly("goal", [](const MotionEncoder& e) -> std::optional<Eigen::Vector3d> {
        if (!e.has_goal()) return std::nullopt;
        return e.goal();
      }, "The goal point of an encoder made by with_goal, else None.")
      .def_property_readonly("normalisation", [](const MotionEncoder& e) { return std::string(MotionEncoder::normalisation_name(e.normalisation())); })
      .def_property_readonly("samples", &MotionEncoder::samples)
      .def_property_readonly("edge_step", &MotionEncoder::edge_step, "Joint-space step edges are drawn at (rad); 0: none.")
      .def(
          "drawn",
          [](const MotionEncoder& e, const ArrayD& path) { return e.drawn(as_matrix(path, "path", e.robot() ? e.robot()->dof() : -1)); },
          py::arg("path"), "The path as r sees it: every edge drawn in pieces no longer than edge_step → (N ≥ n, dof).")
      .def_property_readonly("width", &MotionEncoder::width, "Values per resampled state: 3 (m − 1).")
      .def_property_readonly("num_key_points", &MotionEncoder::num_key_points)
      .def_property_readonly("key_links", &MotionEncoder::key_links)
      .def_property_readonly_static("resampling_rule", [](py::object) { return std::string(MotionEncoder::resampling_rule()); })
      .def(
          "key_points",
          [](const MotionEncoder& e, const ArrayD& path) {
            const RowMatrixXd points = e.key_points(as_matrix(path, "path", e.robot() ? e.robot()->dof() : -1));
            return to_3d(points, points.rows(), e.num_key_points(), 3);
          },
          py::arg("path"), "Key points of a joint-space path (n, dof) → (n, m, 3), model frame, metres.")
      .def(
          "encode",
          [](const MotionEncoder& e, const ArrayD& path) {
            return e.encode(as_matrix(path, "path", e.robot() ? e.robot()->dof() : -1));
          },
          py::arg("path"), "r of a joint-space path (n ≥ 2, dof) → (samples, width).")
      .def(
          "encode_key_points", [](const MotionEncoder& e, const ArrayD& points) { return e.encode_key_points(as_key_points(e, points)); },
          py::arg("points"), "r of a key-point path, (n, m, 3) or (n, 3m) → (samples, width).")
      .def(
          "encode_prefixes",
          [](const MotionEncoder& e, const ArrayD& path, bool every_state) {
            std::vector<int> node_rows;
            const RowMatrixXd drawn = e.drawn(as_matrix(path, "path", e.robot() ? e.robot()->dof() : -1), &node_rows);
            const RowMatrixXd points = e.key_points(drawn);
            if (every_state) return prefix_encodings(e, points);
            return prefix_encodings(e, points, std::vector<int>(node_rows.begin() + 1, node_rows.end()));
          },
          py::arg("path"), py::arg("every_state") = false,
          "r of every prefix s_1..s_j, j = 2 … n, of a joint-space path, each drawn at edge_step → (n − 1, samples, width);\n"
          "every_state=True: of every prefix ending at a drawn state (more samples of the same motion).")
      .def(
          "encode_key_point_prefixes", [](const MotionEncoder& e, const ArrayD& points) { return prefix_encodings(e, as_key_points(e, points)); },
          py::arg("points"), "r of every prefix of a key-point path → (n − 1, samples, width).");
}
