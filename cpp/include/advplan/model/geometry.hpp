#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

namespace advplan {

/// A triangle mesh in its own frame (metres).
struct TriangleMesh {
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> vertices;
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> triangles;
  std::string source;  ///< file it was read from, or empty
};

enum class ShapeType { Sphere, Box, Cylinder, Capsule, Mesh };

const char* to_string(ShapeType type);

/// A collision primitive, centred on its frame's origin; cylinders and capsules run along z.
struct Shape {
  ShapeType type = ShapeType::Sphere;
  /// Sphere: (radius, –, –); Box: full side lengths (x, y, z); Cylinder and Capsule:
  /// (radius, length of the straight part, –). Metres.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  std::shared_ptr<const TriangleMesh> mesh;  ///< only for ShapeType::Mesh

  static Shape sphere(double radius);
  static Shape box(double x, double y, double z);
  static Shape cylinder(double radius, double length);
  static Shape capsule(double radius, double length);
  static Shape from_mesh(std::shared_ptr<const TriangleMesh> mesh);
};

/// Reads a mesh file (STL, OBJ, DAE, … through assimp), scaled per axis.
/// Throws FileNotFound or Error naming the file.
std::shared_ptr<const TriangleMesh> load_mesh(const std::string& path,
                                              const Eigen::Vector3d& scale = Eigen::Vector3d::Ones());

}  // namespace advplan
