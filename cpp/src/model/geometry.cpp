#include "advplan/model/geometry.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace advplan {

const char* to_string(ShapeType type) {
  switch (type) {
    case ShapeType::Sphere: return "sphere";
    case ShapeType::Box: return "box";
    case ShapeType::Cylinder: return "cylinder";
    case ShapeType::Capsule: return "capsule";
    case ShapeType::Mesh: return "mesh";
  }
  return "unknown";
}

namespace {

void require_positive(double value, const char* shape, const char* what) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw std::invalid_argument(std::string(shape) + ": " + what + " must be positive and finite, got " +
                                std::to_string(value));
  }
}

}  // namespace

Shape Shape::sphere(double radius) {
  require_positive(radius, "sphere", "radius");
  return {ShapeType::Sphere, {radius, 0.0, 0.0}, nullptr};
}

Shape Shape::box(double x, double y, double z) {
  require_positive(x, "box", "side x");
  require_positive(y, "box", "side y");
  require_positive(z, "box", "side z");
  return {ShapeType::Box, {x, y, z}, nullptr};
}

Shape Shape::cylinder(double radius, double length) {
  require_positive(radius, "cylinder", "radius");
  require_positive(length, "cylinder", "length");
  return {ShapeType::Cylinder, {radius, length, 0.0}, nullptr};
}

Shape Shape::capsule(double radius, double length) {
  require_positive(radius, "capsule", "radius");
  if (!std::isfinite(length) || length < 0.0) {
    throw std::invalid_argument("capsule: length must be non-negative and finite, got " + std::to_string(length));
  }
  return {ShapeType::Capsule, {radius, length, 0.0}, nullptr};
}

Shape Shape::from_mesh(std::shared_ptr<const TriangleMesh> mesh) {
  if (!mesh) throw std::invalid_argument("mesh: null mesh");
  const auto n_vertices = mesh->vertices.rows();
  if (mesh->triangles.rows() == 0) throw std::invalid_argument("mesh: no triangles");
  if (!mesh->vertices.allFinite()) throw std::invalid_argument("mesh: vertices contain NaN or infinity");
  if (mesh->triangles.minCoeff() < 0 || mesh->triangles.maxCoeff() >= n_vertices) {
    throw std::invalid_argument("mesh: triangle indices must lie in [0, " + std::to_string(n_vertices) +
                                "), got [" + std::to_string(mesh->triangles.minCoeff()) + ", " +
                                std::to_string(mesh->triangles.maxCoeff()) + "]");
  }
  return {ShapeType::Mesh, Eigen::Vector3d::Zero(), std::move(mesh)};
}

}  // namespace advplan
