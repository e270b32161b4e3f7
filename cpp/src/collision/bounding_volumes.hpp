#pragma once
// Bounding volumes that rule out a pair of shapes before FCL sees it: a capsule (a segment swept
// by a ball; a sphere is a capsule of zero length) around every shape, and for boxes the box
// itself. They only ever answer "apart, with room to spare": any pair they cannot separate goes
// to FCL, so culled and unculled checks agree. Inner capsules (inside a shape) let the batch culls
// prove the other answer for a clear penetration, a tenth of a millimetre deep, which FCL reports
// too; anything shallower is FCL's to judge.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "advplan/model/geometry.hpp"

namespace advplan::detail {

/// Room a pair must have to be ruled out (metres, a micron): far above rounding, far below any clearance
/// that matters, so FCL decides every pair that is close to touching.
constexpr double kCullMargin = 1e-6;

/// The segment a → b swept by a ball of `radius`, in some frame; half_length is |b − a| / 2 (kept,
/// as rigid motions do not change it, for the bounding-sphere test that comes first).
struct Capsule {
  Eigen::Vector3d a, b;
  double radius;
  double half_length;
};

inline Capsule make_capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
  return {a, b, radius, (b - a).norm() / 2};
}

/// A capsule that contains `shape` (in the shape's own frame): exact for spheres and capsules; a
/// cylinder's axis with its radius; a box's longest axis end to end with the half-diagonal of its
/// cross-section; a mesh's bounding sphere about its box centre.
inline Capsule bounding_capsule(const Shape& shape) {
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  switch (shape.type) {
    case ShapeType::Sphere: return make_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), shape.size.x());
    case ShapeType::Cylinder:
    case ShapeType::Capsule: {
      const double half = shape.size.y() / 2;
      return make_capsule(-half * z, half * z, shape.size.x());
    }
    case ShapeType::Box: {
      Eigen::Index axis = 0;
      shape.size.maxCoeff(&axis);
      Eigen::Vector3d half = Eigen::Vector3d::Zero();
      half[axis] = shape.size[axis] / 2;
      Eigen::Vector3d cross = shape.size / 2;
      cross[axis] = 0;
      return make_capsule(-half, half, cross.norm());
    }
    case ShapeType::Mesh: {
      const auto& v = shape.mesh->vertices;
      const Eigen::Vector3d centre = (v.colwise().minCoeff() + v.colwise().maxCoeff()).transpose() / 2;
      const double radius = (v.rowwise() - centre.transpose()).rowwise().norm().maxCoeff();
      return make_capsule(centre, centre, radius);
    }
  }
  return make_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), INFINITY);
}

/// Penetration a proof of contact needs (metres, 0.1 mm): FCL's narrow phase finds every contact
/// that deep, so a proven contact is one FCL would report.
constexpr double kProofMargin = 1e-4;

/// A capsule inside `shape` (in its own frame), for proofs that a pair touches: the shape itself
/// for spheres and capsules; a cylinder's axis shortened at both ends by its radius, with that
/// radius (a ball of half its length for a cylinder shorter than it is wide); a box's longest axis
/// shortened by half its shortest side, with that. Radius 0, proving nothing, for a mesh (its box
/// centre may lie outside it).
inline Capsule inner_capsule(const Shape& shape) {
  const auto along = [](int axis, double half_length, double radius) {
    Eigen::Vector3d half = Eigen::Vector3d::Zero();
    half[axis] = std::max(half_length - radius, 0.0);
    return make_capsule(-half, half, std::min(radius, half_length));
  };
  switch (shape.type) {
    case ShapeType::Sphere:
    case ShapeType::Capsule: return bounding_capsule(shape);
    case ShapeType::Cylinder: return along(2, shape.size.y() / 2, shape.size.x());
    case ShapeType::Box: {
      Eigen::Index longest = 0;
      shape.size.maxCoeff(&longest);
      return along(static_cast<int>(longest), shape.size[longest] / 2, shape.size.minCoeff() / 2);
    }
    case ShapeType::Mesh: break;
  }
  return make_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0);
}

inline Capsule transformed(const Eigen::Isometry3d& T, const Capsule& c) { return {T * c.a, T * c.b, c.radius, c.half_length}; }

/// Squared distance from point p to the segment a → b. (The culls compare squares: a square root
/// per test is a good part of their time.)
inline double point_segment_distance_squared(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double length2 = d.squaredNorm();
  const double t = length2 > 0 ? std::clamp((p - a).dot(d) / length2, 0.0, 1.0) : 0.0;
  return (a + t * d - p).squaredNorm();
}

/// Distance from point p to the segment a → b.
inline double point_segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::sqrt(point_segment_distance_squared(p, a, b));
}

/// The square of a lower bound (≥ 0) on the distance between segments p0 → p1 and q0 → q1. The
/// bound is the distance, up to rounding, from the clamped minimisation of |p(s) − q(t)|² over s, t
/// ∈ [0, 1], except for nearly parallel segments (sin θ < 1e-6), where that minimisation loses its
/// precision: there it is the nearest endpoint-to-segment distance less |p1 − p0| sin θ, which the
/// true distance cannot be below.
inline double segment_distance_lower_bound_squared(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                                   const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm();
  if (a == 0.0) return point_segment_distance_squared(p0, q0, q1);
  if (e == 0.0) return point_segment_distance_squared(q0, p0, p1);
  const double b = d1.dot(d2), c = d1.dot(r), f = d2.dot(r);
  const double denominator = a * e - b * b;  // a e sin²θ
  if (denominator <= 1e-12 * a * e) {
    const double nearest_end = std::min({point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1),
                                         point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)});
    const double bound = nearest_end - std::sqrt(std::max(denominator, 0.0) / e);
    return bound > 0 ? bound * bound : 0.0;
  }
  double s = std::clamp((b * f - c * e) / denominator, 0.0, 1.0);
  double t = (b * s + f) / e;
  if (t < 0.0) {
    t = 0.0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1.0) {
    t = 1.0;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return (p0 + s * d1 - (q0 + t * d2)).squaredNorm();
}

/// Two capsules are apart, with kCullMargin to spare. Their bounding spheres first: most pairs of
/// a robot's links are far apart, and that test is a few multiplications.
inline bool capsules_apart(const Capsule& x, const Capsule& y) {
  const double reach = x.radius + y.radius + kCullMargin;
  const double spheres = reach + x.half_length + y.half_length;
  if (((x.a + x.b) - (y.a + y.b)).squaredNorm() > 4 * spheres * spheres) return true;
  if (x.half_length == 0.0 && y.half_length == 0.0) return false;  // two balls: that was exact
  return segment_distance_lower_bound_squared(x.a, x.b, y.a, y.b) > reach * reach;
}

/// A box (full sides `size`) placed by T_world_box; its inverse is kept for point queries.
struct PlacedBox {
  Eigen::Isometry3d T_box_world;
  Eigen::Vector3d half;
};

/// A ball and a box are apart, with kCullMargin to spare (compared as squares: the centre's
/// distance to the box against radius + margin).
inline bool ball_box_apart(const Eigen::Vector3d& centre, double radius, const PlacedBox& box) {
  const Eigen::Vector3d local = box.T_box_world * centre;
  const double outside2 = (local.cwiseAbs() - box.half).cwiseMax(0.0).squaredNorm();
  const double reach = radius + kCullMargin;
  return outside2 > reach * reach;
}

/// A capsule and a box are apart, with kCullMargin to spare. First the ball about the capsule's
/// midpoint that holds it (radius + half its length): enough for a far pair. Near the box that ball
/// is loose (a long link's capsule, lying along a face, would need its half-length to spare), so
/// then a separating axis: one of the box's three, or the segment's direction crossed with one of
/// them. Along an axis n the capsule reaches |n·e| + radius·|n| from its midpoint c (e: half the
/// segment), the box Σ half_i |n_i| from its centre; apart when |n·c| exceeds the two together.
inline bool capsule_box_apart(const Capsule& x, const PlacedBox& box) {
  const Eigen::Vector3d a = box.T_box_world * x.a, b = box.T_box_world * x.b;
  const Eigen::Vector3d c = (a + b) / 2, e = (b - a) / 2;
  const double reach = x.radius + kCullMargin;
  const double outside2 = (c.cwiseAbs() - box.half).cwiseMax(0.0).squaredNorm();
  if (outside2 > (reach + x.half_length) * (reach + x.half_length)) return true;
  if (x.half_length == 0.0) return false;  // a ball: that was exact
  if (((c.cwiseAbs() - e.cwiseAbs() - box.half).array() > reach).any()) return true;
  for (int i = 0; i < 3; ++i) {
    // n = e × (axis i) = (…, e_k, −e_j) in the axes j, k after i.
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    const double gap = std::abs(c[j] * e[k] - c[k] * e[j]) - box.half[j] * std::abs(e[k]) - box.half[k] * std::abs(e[j]);
    if (gap > 0 && gap * gap > reach * reach * (e[j] * e[j] + e[k] * e[k])) return true;
  }
  return false;
}

}  // namespace advplan::detail
