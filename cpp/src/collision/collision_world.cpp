#include "advplan/collision/collision_world.hpp"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

#include "advplan/error.hpp"
#include "collision/batch_cull.hpp"
#include "collision/bounding_volumes.hpp"
#include "simd/dispatch.hpp"

namespace advplan {

namespace {

std::shared_ptr<fcl::CollisionGeometryd> make_fcl_geometry(const Shape& shape) {
  switch (shape.type) {
    case ShapeType::Sphere: return std::make_shared<fcl::Sphered>(shape.size.x());
    case ShapeType::Box: return std::make_shared<fcl::Boxd>(shape.size.x(), shape.size.y(), shape.size.z());
    case ShapeType::Cylinder: return std::make_shared<fcl::Cylinderd>(shape.size.x(), shape.size.y());
    case ShapeType::Capsule: return std::make_shared<fcl::Capsuled>(shape.size.x(), shape.size.y());
    case ShapeType::Mesh: {
      auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
      const auto& mesh = *shape.mesh;
      std::vector<fcl::Vector3d> vertices(static_cast<std::size_t>(mesh.vertices.rows()));
      for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) vertices[i] = mesh.vertices.row(i).transpose();
      std::vector<fcl::Triangle> triangles(static_cast<std::size_t>(mesh.triangles.rows()));
      for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i) {
        triangles[i] = fcl::Triangle(mesh.triangles(i, 0), mesh.triangles(i, 1), mesh.triangles(i, 2));
      }
      model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(vertices.size()));
      model->addSubModel(vertices, triangles);
      model->endModel();
      model->computeLocalAABB();
      return model;
    }
  }
  throw std::invalid_argument("unknown shape type");
}

void check_rigid_pose(const Eigen::Isometry3d& T, const std::string& what) {
  if (!T.matrix().allFinite()) throw std::invalid_argument(what + ": pose contains NaN or infinity");
  const Eigen::Matrix3d R = T.linear();
  if (!(R.transpose() * R).isIdentity(1e-6) || std::abs(R.determinant() - 1.0) > 1e-6) {
    throw std::invalid_argument(what + ": pose rotation is not a rotation matrix");
  }
}

bool stop_at_first_contact(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b, void* data) {
  auto* found = static_cast<bool*>(data);
  if (*found) return true;
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(a, b, request, result);
  *found = result.isCollision();
  return *found;
}

/// CollisionWorkspace::posed's bits.
constexpr char kCapsulePlaced = 1, kObjectPosed = 2;

/// The batch culls pay for themselves when they settle (prove free or in contact) more than about
/// one state in kCullWorthwhile (a call costs about a quarter of a one-state check of the primitive
/// Panda); each window of kCullWindow calls that settles fewer pauses them for kCullPause states,
/// then they try again.
constexpr int kCullWindow = 32, kCullWorthwhile = 8;
constexpr long long kCullPause = 4096;

/// batch ← states first, first + 1, … (fill(k, row) writes state k), as many as there are of
/// `count` up to batch_cull::kLanes, unused lanes repeating the last; returns how many are real.
template <class Fill>
int fill_lanes(std::size_t first, std::size_t count, int dof, const Fill& fill, std::vector<double>& batch) {
  const int lanes = static_cast<int>(std::min<std::size_t>(batch_cull::kLanes, count - first));
  for (int l = 0; l < batch_cull::kLanes; ++l) fill(first + static_cast<std::size_t>(std::min(l, lanes - 1)), batch.data() + l * dof);
  return lanes;
}

/// Lane l's state of a batch.
Eigen::Map<const Eigen::VectorXd> lane_state(const std::vector<double>& batch, int l, int dof) {
  return Eigen::Map<const Eigen::VectorXd>(batch.data() + l * dof, dof);
}

/// Where a motion's check stands: its states are i / n of the way, the end (i = n) first when it
/// is not known valid, then i = 1 … n−1 in van der Corput order — i at the level of its lowest set
/// bit, so the first checks halve the motion, the next quarter it, and so on.
struct MotionCursor {
  long long n = 0;
  long long i = 0;       ///< the next interior state
  long long stride = 0;  ///< i's level: i is an odd multiple of it; 0: no interior state left
  bool end_first = false;

  MotionCursor(long long steps, bool end_unknown) : n(steps), end_first(end_unknown) {
    stride = 1;
    while (stride < n) stride <<= 1;
    i = stride;
    descend();
  }
  bool done() const { return !end_first && stride == 0; }
  /// The state to check now; moves on to the next.
  long long take() {
    if (end_first) {
      end_first = false;
      return n;
    }
    const long long state = i;
    i += 2 * stride;
    descend();
    return state;
  }

 private:
  /// Past the level's last state: the first of the next level down.
  void descend() {
    while (stride > 0 && i >= n) {
      stride >>= 1;
      i = stride;
    }
  }
};

}  // namespace

class CollisionWorkspace {
 public:
  FkWorkspace fk;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> objects;  ///< one per robot shape
  std::vector<detail::Capsule> capsules;                          ///< per robot shape, in the model frame
  std::vector<Eigen::Vector3d> link_centres;                      ///< per LinkBall, in the model frame
  /// Per robot shape, what is placed for the current state: kCapsulePlaced, kObjectPosed (bits).
  std::vector<char> posed;
  std::vector<double> batch;                                      ///< batch_cull::kLanes states, row by row
  std::vector<double> cull_scratch;                               ///< the batch culls' room
  std::vector<MotionCursor> cursors;                          ///< per motion: the next of its states to check
  std::vector<std::pair<std::size_t, long long>> unsettled;  ///< (motion, its state i) the batch culls left
  std::vector<std::size_t> live;                               ///< motions with states still to check
  /// The batch culls' recent record: lanes filled and settled in the current window of calls, and
  /// how many states still to check one by one after a window in which they settled too few (the
  /// meshed Panda's loose bounding spheres prove none free: there they only cost).
  int window_calls = 0, window_lanes = 0, window_settled = 0;
  long long paused_states = 0;
};

void CollisionWorkspaceDeleter::operator()(CollisionWorkspace* ws) const { delete ws; }

struct CollisionWorld::Impl {
  struct RobotShape {
    int link;
    Eigen::Isometry3d T_link_shape;
    std::shared_ptr<fcl::CollisionGeometryd> geometry;
    detail::Capsule capsule_in_link;  ///< bounds the shape
    detail::Capsule core_in_link;     ///< lies inside it (inner_capsule)
    bool is_box;
    detail::PlacedBox box_in_link;    ///< a box: the link in the box's frame, half its sides
  };
  struct Obstacle {
    Shape shape;
    Eigen::Isometry3d T_world_obstacle;
    std::unique_ptr<fcl::CollisionObjectd> object;
    detail::Capsule capsule;  ///< bounds the obstacle, in the world frame
    detail::Capsule core;     ///< lies inside it, in the world frame
    detail::PlacedBox box;    ///< the obstacle itself, when it is a box

    void place(const Eigen::Isometry3d& T) {
      T_world_obstacle = T;
      capsule = detail::transformed(T, detail::bounding_capsule(shape));
      core = detail::transformed(T, detail::inner_capsule(shape));
      box = {T.inverse(), shape.size / 2};
    }
  };

  /// A ball around every shape of one link (their bounding capsules), in the link's frame: one test
  /// rules out all of a link's shapes against an obstacle, or all pairs of two links' shapes.
  struct LinkBall {
    int link;
    Eigen::Vector3d centre;
    double radius;
    std::vector<int> shapes;  ///< indices into robot_shapes
  };
  /// The self-collision shape pairs of two links (indices into link_balls).
  struct LinkPair {
    int a, b;
    std::vector<std::pair<int, int>> shape_pairs;
  };

  std::vector<RobotShape> robot_shapes;
  std::vector<std::pair<int, int>> self_shape_pairs;
  std::vector<LinkBall> link_balls;
  std::vector<LinkPair> self_link_pairs;  ///< self_shape_pairs grouped by their links
  std::map<std::string, Obstacle> obstacles;
  std::vector<const Obstacle*> obstacle_list;  ///< the same, for the culling loop
  fcl::DynamicAABBTreeCollisionManagerd manager;

  void list_obstacles() {
    obstacle_list.clear();
    for (const auto& [_, obstacle] : obstacles) obstacle_list.push_back(&obstacle);
    list_obstacles_for_culls();
  }

  /// The robot, its balls and pairs and the obstacles as the batch culls read them.
  struct CullArrays {
    std::vector<int> parent, joint_kind, active, origin_rotates, origin_permutation, axis_others, ball_link, ball_shapes_begin, ball_shapes,
        shape_link, shape_is_box, obstacle_is_box, obstacle_box_aligned, pair_ball;
    std::vector<double> held;
    std::vector<batch_cull::Real> origin, origin_sign, axis_sign, axis, ball_centre, ball_radius, shape_capsule, shape_core, shape_box,
        obstacle_capsule, obstacle_core, obstacle_box;
    /// How far from the origin the robot anywhere in its limits, and the obstacles, reach: the
    /// float lanes' rounding grows with it (batch_cull::float_margin).
    double robot_extent = 0, obstacle_extent = 0;
    /// The most an origin's rotation entry moved when stored as a signed permutation's 0 or ±1.
    double origin_snap = 0;
    batch_cull::Model model;
  } cull;
  batch_cull::Settle settle_kernel = batch_cull::fastest();

  using Reals = std::vector<batch_cull::Real>;
  static void append(Reals& out, std::initializer_list<double> numbers) {
    for (double x : numbers) out.push_back(static_cast<batch_cull::Real>(x));
  }
  static void append_pose(Reals& out, const Eigen::Isometry3d& T) {
    for (int i = 0; i < 3; ++i) append(out, {T.linear()(i, 0), T.linear()(i, 1), T.linear()(i, 2)});
    append(out, {T.translation().x(), T.translation().y(), T.translation().z()});
  }
  static void append_capsule(Reals& out, const detail::Capsule& c) {
    append(out, {c.a.x(), c.a.y(), c.a.z(), c.b.x(), c.b.y(), c.b.z(), c.radius, c.half_length});
  }
  static double capsule_extent(const detail::Capsule& c) { return std::max(c.a.norm(), c.b.norm()) + c.radius; }
  /// When every entry of R is within 1e-9 of 0 or ±1 and the ±1 make a signed permutation (URDF's
  /// rpy in quarter turns, whose cosines round to 6e-17, not 0): R ← that permutation (column j is
  /// sign[j] times axis from[j]); returns the largest change of an entry. Otherwise −1, R as it was.
  static double snap_to_signed_permutation(Eigen::Ref<Eigen::Matrix3d> R, int* from, double* sign) {
    constexpr double kSnap = 1e-9;
    Eigen::Matrix3d snapped = Eigen::Matrix3d::Zero();
    double moved = 0;
    for (int j = 0; j < 3; ++j) {
      int ones = 0;
      for (int k = 0; k < 3; ++k) {
        const double x = R(k, j), nearest = std::abs(x) > 0.5 ? std::copysign(1.0, x) : 0.0;
        if (std::abs(x - nearest) > kSnap) return -1;
        moved = std::max(moved, std::abs(x - nearest));
        if (nearest != 0) {
          ++ones;
          from[j] = k;
          sign[j] = nearest;
          snapped(k, j) = nearest;
        }
      }
      if (ones != 1) return -1;
    }
    if (std::abs(std::abs(snapped.determinant()) - 1.0) > 0.5) return -1;  // two columns on one axis
    R = snapped;
    return moved;
  }

  /// The culls' margins for the current robot and obstacles.
  void set_cull_margins() {
    auto& m = cull.model;
    const double extent = std::max(cull.robot_extent, cull.obstacle_extent);
    // A rotation off by at most `snap` per entry moves a point at distance r by at most 3 · snap · r;
    // through every link of a chain, at most links times that.
    const double margin = batch_cull::float_margin(extent, m.num_links, detail::kCullMargin) + 3.0 * m.num_links * cull.origin_snap * extent;
    m.margin = static_cast<batch_cull::Real>(margin);
    m.proof_margin = static_cast<batch_cull::Real>(detail::kProofMargin + margin);
  }

  /// cull's robot part, from the model, robot_shapes, link_balls and self_link_pairs (once).
  void list_robot_for_culls(const RobotModel& robot, const CollisionSettings& settings) {
    auto& c = cull;
    std::vector<double> link_extent(static_cast<std::size_t>(robot.num_links()), 0.0);
    for (int link = 0; link < robot.num_links(); ++link) {
      if (link == 0) {  // the root: at the identity, never read
        c.parent.push_back(-1);
        c.joint_kind.push_back(batch_cull::kFixed);
        c.active.push_back(-1);
        c.held.push_back(0);
        append_pose(c.origin, Eigen::Isometry3d::Identity());
        c.origin_rotates.push_back(batch_cull::kIdentity);
        append(c.origin_sign, {1, 1, 1});
        c.origin_permutation.insert(c.origin_permutation.end(), {0, 1, 2});
        c.axis_others.insert(c.axis_others.end(), {1, 2});
        c.axis_sign.push_back(1);
        append(c.axis, {0, 0, 1});
        continue;
      }
      const Joint& joint = robot.joints()[robot.links()[link].parent_joint];
      c.parent.push_back(joint.parent_link);
      switch (joint.type) {
        case JointType::Fixed: c.joint_kind.push_back(batch_cull::kFixed); break;
        case JointType::Revolute:
        case JointType::Continuous:
          c.joint_kind.push_back(joint.axis_index >= 0 ? batch_cull::kRevoluteAboutCoordinateAxis : batch_cull::kRevolute);
          break;
        case JointType::Prismatic: c.joint_kind.push_back(batch_cull::kPrismatic); break;
      }
      c.active.push_back(joint.active_index);
      c.held.push_back(joint.held_position);
      Eigen::Isometry3d origin = joint.T_parent_joint;
      int permutation[3] = {0, 1, 2};
      double sign[3] = {1, 1, 1};
      int rotation = joint.origin_rotates ? batch_cull::kGeneral : batch_cull::kIdentity;
      if (joint.origin_rotates) {
        if (const double snap = snap_to_signed_permutation(origin.linear(), permutation, sign); snap >= 0) {
          rotation = batch_cull::kSignedPermutation;
          c.origin_snap = std::max(c.origin_snap, snap);
        }
      }
      append_pose(c.origin, origin);
      c.origin_rotates.push_back(rotation);
      append(c.origin_sign, {sign[0], sign[1], sign[2]});
      c.origin_permutation.insert(c.origin_permutation.end(), permutation, permutation + 3);
      c.axis_others.insert(c.axis_others.end(), {(joint.axis_index + 1) % 3, (joint.axis_index + 2) % 3});
      c.axis_sign.push_back(static_cast<batch_cull::Real>(joint.axis_sign));
      append(c.axis, {joint.axis.x(), joint.axis.y(), joint.axis.z()});
      // Each link is at most its joint's offset (and slide) farther out than its parent.
      const double slide = joint.type == JointType::Prismatic ? std::max(std::abs(joint.lower), std::abs(joint.upper)) : 0.0;
      link_extent[static_cast<std::size_t>(link)] =
          link_extent[static_cast<std::size_t>(joint.parent_link)] + joint.T_parent_joint.translation().norm() + slide;
    }
    for (const auto& ball : link_balls) {
      c.ball_link.push_back(ball.link);
      append(c.ball_centre, {ball.centre.x(), ball.centre.y(), ball.centre.z()});
      append(c.ball_radius, {ball.radius});
      c.robot_extent = std::max(c.robot_extent, link_extent[static_cast<std::size_t>(ball.link)] + ball.centre.norm() + ball.radius);
      c.ball_shapes_begin.push_back(static_cast<int>(c.ball_shapes.size()));
      c.ball_shapes.insert(c.ball_shapes.end(), ball.shapes.begin(), ball.shapes.end());
    }
    c.ball_shapes_begin.push_back(static_cast<int>(c.ball_shapes.size()));
    for (const auto& shape : robot_shapes) {
      c.shape_link.push_back(shape.link);
      append_capsule(c.shape_capsule, shape.capsule_in_link);
      append_capsule(c.shape_core, shape.core_in_link);
      c.shape_is_box.push_back(shape.is_box ? 1 : 0);
      append_pose(c.shape_box, shape.box_in_link.T_box_world);
      append(c.shape_box, {shape.box_in_link.half.x(), shape.box_in_link.half.y(), shape.box_in_link.half.z()});
      c.robot_extent = std::max(c.robot_extent, link_extent[static_cast<std::size_t>(shape.link)] + capsule_extent(shape.capsule_in_link));
    }
    for (const auto& pair : self_link_pairs) {
      // Pairs are left out by links (adjacent, rigidly attached, disabled), so a pair of links has
      // every pair of their shapes, which is what the batch culls test.
      if (pair.shape_pairs.size() != link_balls[pair.a].shapes.size() * link_balls[pair.b].shapes.size()) {
        throw std::logic_error("CollisionWorld: the self-collision shape pairs of two links are not all of them");
      }
      c.pair_ball.insert(c.pair_ball.end(), {pair.a, pair.b});
    }
    auto& m = c.model;
    m.dof = robot.dof();
    m.num_links = robot.num_links();
    m.parent = c.parent.data();
    m.joint_kind = c.joint_kind.data();
    m.active = c.active.data();
    m.held = c.held.data();
    m.origin = c.origin.data();
    m.origin_rotates = c.origin_rotates.data();
    m.origin_permutation = c.origin_permutation.data();
    m.axis_others = c.axis_others.data();
    m.origin_sign = c.origin_sign.data();
    m.axis_sign = c.axis_sign.data();
    m.axis = c.axis.data();
    m.num_balls = static_cast<int>(link_balls.size());
    m.ball_link = c.ball_link.data();
    m.ball_centre = c.ball_centre.data();
    m.ball_radius = c.ball_radius.data();
    m.ball_shapes_begin = c.ball_shapes_begin.data();
    m.ball_shapes = c.ball_shapes.data();
    m.num_shapes = static_cast<int>(robot_shapes.size());
    m.shape_link = c.shape_link.data();
    m.shape_capsule = c.shape_capsule.data();
    m.shape_core = c.shape_core.data();
    m.shape_is_box = c.shape_is_box.data();
    m.shape_box = c.shape_box.data();
    // Self-collision off: no pairs to rule out.
    m.num_pairs = settings.self_collision ? static_cast<int>(self_link_pairs.size()) : 0;
    m.pair_ball = c.pair_ball.data();
    set_cull_margins();
  }

  /// cull's obstacle part, after every change of the obstacles.
  void list_obstacles_for_culls() {
    auto& c = cull;
    c.obstacle_is_box.clear();
    c.obstacle_capsule.clear();
    c.obstacle_core.clear();
    c.obstacle_box.clear();
    c.obstacle_box_aligned.clear();
    c.obstacle_extent = 0;
    for (const Obstacle* obstacle : obstacle_list) {
      c.obstacle_extent = std::max(c.obstacle_extent, capsule_extent(obstacle->capsule));
      c.obstacle_is_box.push_back(obstacle->shape.type == ShapeType::Box ? 1 : 0);
      append_capsule(c.obstacle_capsule, obstacle->capsule);
      append_capsule(c.obstacle_core, obstacle->core);
      const std::size_t first = c.obstacle_box.size();
      append_pose(c.obstacle_box, obstacle->box.T_box_world);
      append(c.obstacle_box, {obstacle->box.half.x(), obstacle->box.half.y(), obstacle->box.half.z()});
      bool aligned = true;  // the rotation's rows as the kernel reads them, exactly the identity's
      for (int i = 0; i < 9; ++i) aligned = aligned && c.obstacle_box[first + static_cast<std::size_t>(i)] == (i % 4 == 0 ? 1.0f : 0.0f);
      c.obstacle_box_aligned.push_back(aligned ? 1 : 0);
    }
    c.model.num_obstacles = static_cast<int>(obstacle_list.size());
    c.model.obstacle_is_box = c.obstacle_is_box.data();
    c.model.obstacle_capsule = c.obstacle_capsule.data();
    c.model.obstacle_core = c.obstacle_core.data();
    c.model.obstacle_box = c.obstacle_box.data();
    c.model.obstacle_box_aligned = c.obstacle_box_aligned.data();
    set_cull_margins();
  }

  /// What the batch culls settle of the states in ws.batch (nothing without bounding volumes).
  batch_cull::Verdicts settle(const CollisionSettings& settings, CollisionWorkspace& ws, bool first_contact_ends) const {
    if (!settings.bounding_volumes) return {};
    return settle_kernel(cull.model, ws.batch.data(), ws.cull_scratch.data(), first_contact_ends);
  }

  /// settle() for a call whose first `lanes` states are real, unless the culls are paused; keeps
  /// their record (kCullWorthwhile). Which answers come back never depends on this, only how fast:
  /// every state they do not settle is checked alone.
  batch_cull::Verdicts settle_unless_paused(const CollisionSettings& settings, CollisionWorkspace& ws, int lanes,
                                            bool first_contact_ends) const {
    if (ws.paused_states > 0) {
      ws.paused_states -= lanes;
      return {};
    }
    const batch_cull::Verdicts settled = settle(settings, ws, first_contact_ends);
    const unsigned real = (1u << lanes) - 1;
    ws.window_lanes += lanes;
    ws.window_settled += std::popcount((settled.free | settled.colliding) & real);
    if (++ws.window_calls == kCullWindow) {
      if (ws.window_settled * kCullWorthwhile < ws.window_lanes) ws.paused_states = kCullPause;
      ws.window_calls = ws.window_lanes = ws.window_settled = 0;
    }
    return settled;
  }

  std::mutex pool_mutex;
  std::vector<CollisionWorkspacePtr> pool;

  /// Poses the robot's FCL objects for q (FK included).
  void pose_robot(const RobotModel& robot, const Eigen::Ref<const Eigen::VectorXd>& q, CollisionWorkspace& ws) const {
    robot.forward_kinematics_unchecked(q, ws.fk);
    for (std::size_t i = 0; i < robot_shapes.size(); ++i) {
      const auto& shape = robot_shapes[i];
      ws.objects[i]->setTransform(ws.fk.T_model_link[shape.link] * shape.T_link_shape);
      ws.objects[i]->computeAABB();
    }
  }

  /// Whether the robot at q collides, for a q within the limits. With bounding volumes, FK places
  /// the links' balls, and a shape's capsule only where its link's ball cannot settle the question;
  /// an FCL object is posed, and FCL asked, only for pairs the bounding volumes cannot separate.
  /// Without, every shape is posed and FCL's broadphase sees every pair.
  bool collides(const RobotModel& robot, const CollisionSettings& settings, const Eigen::Ref<const Eigen::VectorXd>& q,
                CollisionWorkspace& ws) const {
    if (!settings.bounding_volumes) {
      pose_robot(robot, q, ws);
      return posed_robot_collides(settings, ws);
    }
    robot.forward_kinematics_unchecked(q, ws.fk);
    std::fill(ws.posed.begin(), ws.posed.end(), 0);
    for (std::size_t k = 0; k < link_balls.size(); ++k) ws.link_centres[k] = ws.fk.T_model_link[link_balls[k].link] * link_balls[k].centre;
    // Capsules and FCL objects are placed when first asked for: most links' balls rule out every
    // obstacle and every other link, and their shapes are then never looked at.
    const auto capsule = [&](std::size_t i) -> const detail::Capsule& {
      if (!(ws.posed[i] & kCapsulePlaced)) {
        ws.capsules[i] = detail::transformed(ws.fk.T_model_link[robot_shapes[i].link], robot_shapes[i].capsule_in_link);
        ws.posed[i] |= kCapsulePlaced;
      }
      return ws.capsules[i];
    };
    const auto pose = [&](std::size_t i) {
      if (ws.posed[i] & kObjectPosed) return;
      ws.objects[i]->setTransform(ws.fk.T_model_link[robot_shapes[i].link] * robot_shapes[i].T_link_shape);
      ws.objects[i]->computeAABB();
      ws.posed[i] |= kObjectPosed;
    };
    fcl::CollisionRequestd request;
    for (std::size_t k = 0; k < link_balls.size(); ++k) {
      for (const Obstacle* obstacle : obstacle_list) {
        const auto& c = obstacle->capsule;
        // A link of one shape has that shape's own tests, at least as tight, next.
        if (link_balls[k].shapes.size() > 1) {
          // A box's capsule holds the box: against the box itself the test is tighter.
          if (obstacle->shape.type == ShapeType::Box) {
            if (detail::ball_box_apart(ws.link_centres[k], link_balls[k].radius, obstacle->box)) continue;
          } else {
            const double reach = link_balls[k].radius + c.radius + detail::kCullMargin;
            if (detail::point_segment_distance_squared(ws.link_centres[k], c.a, c.b) > reach * reach) continue;
          }
        }
        if (shapes_collide_with(link_balls[k].shapes, *obstacle, ws, capsule, pose, request)) return true;
      }
    }
    if (settings.self_collision) {
      for (const auto& pair : self_link_pairs) {
        const double reach = link_balls[pair.a].radius + link_balls[pair.b].radius + detail::kCullMargin;
        if (pair.shape_pairs.size() > 1 && (ws.link_centres[pair.a] - ws.link_centres[pair.b]).squaredNorm() > reach * reach) {
          continue;
        }
        for (const auto& [a, b] : pair.shape_pairs) {
          if (detail::capsules_apart(capsule(a), capsule(b))) continue;
          pose(a);
          pose(b);
          if (!ws.objects[a]->getAABB().overlap(ws.objects[b]->getAABB())) continue;
          fcl::CollisionResultd result;
          fcl::collide(ws.objects[a].get(), ws.objects[b].get(), request, result);
          if (result.isCollision()) return true;
        }
      }
    }
    return false;
  }

  /// Whether one of `shapes` touches the obstacle: their own bounding volumes (capsule(i)) first,
  /// then FCL (after pose(i)).
  template <class PlaceCapsule, class Pose>
  bool shapes_collide_with(const std::vector<int>& shapes, const Obstacle& obstacle, CollisionWorkspace& ws,
                           const PlaceCapsule& capsule, const Pose& pose, const fcl::CollisionRequestd& request) const {
    for (const int i : shapes) {
      const detail::Capsule& placed = capsule(i);
      if (detail::capsules_apart(placed, obstacle.capsule)) continue;
      if (obstacle.shape.type == ShapeType::Box && detail::capsule_box_apart(placed, obstacle.box)) continue;
      pose(i);
      if (!ws.objects[i]->getAABB().overlap(obstacle.object->getAABB())) continue;
      // In the order FCL's broadphase passes the pair (obstacle first): at a touching contact the
      // narrow phase's answer can depend on it.
      fcl::CollisionResultd result;
      fcl::collide(obstacle.object.get(), ws.objects[i].get(), request, result);
      if (result.isCollision()) return true;
    }
    return false;
  }

  /// link_balls and self_link_pairs from robot_shapes and self_shape_pairs.
  void group_by_link() {
    std::map<int, int> ball_of_link;
    for (std::size_t i = 0; i < robot_shapes.size(); ++i) {
      const int link = robot_shapes[i].link;
      if (!ball_of_link.count(link)) {
        ball_of_link[link] = static_cast<int>(link_balls.size());
        link_balls.push_back({link, Eigen::Vector3d::Zero(), 0.0, {}});
      }
      link_balls[ball_of_link[link]].shapes.push_back(static_cast<int>(i));
    }
    for (auto& ball : link_balls) {
      // Centred between the extremes of the capsules' ends; the radius reaches the farthest ball.
      Eigen::Vector3d low = Eigen::Vector3d::Constant(INFINITY), high = -low;
      for (const int i : ball.shapes) {
        const auto& c = robot_shapes[i].capsule_in_link;
        low = low.cwiseMin(c.a).cwiseMin(c.b);
        high = high.cwiseMax(c.a).cwiseMax(c.b);
      }
      ball.centre = (low + high) / 2;
      for (const int i : ball.shapes) {
        const auto& c = robot_shapes[i].capsule_in_link;
        ball.radius = std::max(ball.radius, std::max((c.a - ball.centre).norm(), (c.b - ball.centre).norm()) + c.radius);
      }
    }
    std::map<std::pair<int, int>, int> group;
    for (const auto& [a, b] : self_shape_pairs) {
      const auto key = std::make_pair(ball_of_link[robot_shapes[a].link], ball_of_link[robot_shapes[b].link]);
      if (!group.count(key)) {
        group[key] = static_cast<int>(self_link_pairs.size());
        self_link_pairs.push_back({key.first, key.second, {}});
      }
      self_link_pairs[group[key]].shape_pairs.emplace_back(a, b);
    }
  }

  bool posed_robot_collides(const CollisionSettings& settings, CollisionWorkspace& ws) const {
    if (!obstacles.empty()) {
      for (auto& object : ws.objects) {
        bool found = false;
        manager.collide(object.get(), &found, stop_at_first_contact);
        if (found) return true;
      }
    }
    if (settings.self_collision) {
      fcl::CollisionRequestd request;
      for (const auto& [a, b] : self_shape_pairs) {
        if (!ws.objects[a]->getAABB().overlap(ws.objects[b]->getAABB())) continue;
        fcl::CollisionResultd result;
        fcl::collide(ws.objects[a].get(), ws.objects[b].get(), request, result);
        if (result.isCollision()) return true;
      }
    }
    return false;
  }
};

class CollisionWorld::PooledWorkspace {
 public:
  PooledWorkspace(const CollisionWorld& world, CollisionWorkspacePtr ws)
      : world_(world), ws_(std::move(ws)) {}
  PooledWorkspace(const PooledWorkspace&) = delete;
  ~PooledWorkspace() {
    std::lock_guard<std::mutex> lock(world_.impl_->pool_mutex);
    world_.impl_->pool.push_back(std::move(ws_));
  }
  CollisionWorkspace& operator*() { return *ws_; }

 private:
  const CollisionWorld& world_;
  CollisionWorkspacePtr ws_;
};

CollisionWorld::CollisionWorld(std::shared_ptr<const RobotModel> robot, CollisionSettings settings)
    : robot_(std::move(robot)), settings_(settings), impl_(std::make_unique<Impl>()) {
  if (!robot_) throw std::invalid_argument("CollisionWorld: robot is null");
  const RobotModel& model = *robot_;
  const int n_links = model.num_links();
  for (int link = 0; link < n_links; ++link) {
    for (const auto& element : model.links()[link].collision) {
      impl_->robot_shapes.push_back({link, element.T_link_shape, make_fcl_geometry(element.shape),
                                     detail::transformed(element.T_link_shape, detail::bounding_capsule(element.shape)),
                                     detail::transformed(element.T_link_shape, detail::inner_capsule(element.shape)),
                                     element.shape.type == ShapeType::Box,
                                     {element.T_link_shape.inverse(), element.shape.size / 2}});
    }
  }
  // Adjacent links: one is the other's nearest ancestor that has collision geometry, so links
  // without geometry between them (the axes of a spherical joint, say) do not hide adjacency.
  std::vector<int> geometric_parent(n_links, -1);
  for (int link = 1; link < n_links; ++link) {
    int up = model.joints()[model.links()[link].parent_joint].parent_link;
    while (up > 0 && model.links()[up].collision.empty()) up = model.joints()[model.links()[up].parent_joint].parent_link;
    geometric_parent[link] = model.links()[up].collision.empty() ? -1 : up;
  }
  std::set<std::pair<int, int>> link_pairs;
  for (std::size_t i = 0; i < impl_->robot_shapes.size(); ++i) {
    for (std::size_t j = i + 1; j < impl_->robot_shapes.size(); ++j) {
      const int a = impl_->robot_shapes[i].link;
      const int b = impl_->robot_shapes[j].link;
      if (a == b || model.moving_joint_of(a) == model.moving_joint_of(b)) continue;  // rigidly attached
      if (geometric_parent[a] == b || geometric_parent[b] == a) continue;
      if (model.disabled_collision_pairs().count({std::min(a, b), std::max(a, b)})) continue;
      impl_->self_shape_pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
      link_pairs.insert({std::min(a, b), std::max(a, b)});
    }
  }
  self_link_pairs_.assign(link_pairs.begin(), link_pairs.end());
  impl_->group_by_link();
  impl_->list_robot_for_culls(model, settings_);
  impl_->list_obstacles_for_culls();
  impl_->manager.setup();
}

CollisionWorld::~CollisionWorld() = default;

void CollisionWorld::add_obstacle(const std::string& name, const Shape& shape, const Eigen::Isometry3d& T_world_obstacle) {
  if (name.empty()) throw std::invalid_argument("add_obstacle: the name is empty");
  if (impl_->obstacles.count(name)) throw std::invalid_argument("add_obstacle: an obstacle named '" + name + "' exists");
  check_rigid_pose(T_world_obstacle, "obstacle '" + name + "'");
  if (shape.type == ShapeType::Mesh) Shape::from_mesh(shape.mesh);  // validates the mesh
  auto object = std::make_unique<fcl::CollisionObjectd>(make_fcl_geometry(shape), T_world_obstacle);
  object->computeAABB();
  impl_->manager.registerObject(object.get());
  impl_->manager.update();
  Impl::Obstacle obstacle{shape, T_world_obstacle, std::move(object), {}, {}, {}};
  obstacle.place(T_world_obstacle);
  impl_->obstacles.emplace(name, std::move(obstacle));
  impl_->list_obstacles();
}

void CollisionWorld::move_obstacle(const std::string& name, const Eigen::Isometry3d& T_world_obstacle) {
  auto it = impl_->obstacles.find(name);
  if (it == impl_->obstacles.end()) throw std::invalid_argument("move_obstacle: no obstacle named '" + name + "'");
  check_rigid_pose(T_world_obstacle, "obstacle '" + name + "'");
  it->second.place(T_world_obstacle);
  it->second.object->setTransform(T_world_obstacle);
  it->second.object->computeAABB();
  impl_->manager.update(it->second.object.get());
  impl_->list_obstacles_for_culls();
}

void CollisionWorld::remove_obstacle(const std::string& name) {
  auto it = impl_->obstacles.find(name);
  if (it == impl_->obstacles.end()) throw std::invalid_argument("remove_obstacle: no obstacle named '" + name + "'");
  impl_->manager.unregisterObject(it->second.object.get());
  impl_->manager.update();
  impl_->obstacles.erase(it);
  impl_->list_obstacles();
}

bool CollisionWorld::has_obstacle(const std::string& name) const { return impl_->obstacles.count(name) > 0; }

std::vector<std::string> CollisionWorld::obstacle_names() const {
  std::vector<std::string> names;
  for (const auto& [name, _] : impl_->obstacles) names.push_back(name);
  return names;
}

Eigen::Isometry3d CollisionWorld::obstacle_pose(const std::string& name) const {
  auto it = impl_->obstacles.find(name);
  if (it == impl_->obstacles.end()) throw std::invalid_argument("no obstacle named '" + name + "'");
  return it->second.T_world_obstacle;
}

const Shape& CollisionWorld::obstacle_shape(const std::string& name) const {
  auto it = impl_->obstacles.find(name);
  if (it == impl_->obstacles.end()) throw std::invalid_argument("no obstacle named '" + name + "'");
  return it->second.shape;
}

CollisionWorkspacePtr CollisionWorld::make_workspace() const {
  CollisionWorkspacePtr ws(new CollisionWorkspace);
  ws->fk = robot_->make_workspace();
  for (const auto& shape : impl_->robot_shapes) ws->objects.push_back(std::make_unique<fcl::CollisionObjectd>(shape.geometry));
  ws->capsules.resize(impl_->robot_shapes.size());
  ws->link_centres.resize(impl_->link_balls.size());
  ws->posed.resize(impl_->robot_shapes.size());
  ws->batch.resize(static_cast<std::size_t>(batch_cull::kLanes) * robot_->dof());
  ws->cull_scratch.resize(batch_cull::scratch_size(impl_->cull.model));
  return ws;
}

CollisionWorld::PooledWorkspace CollisionWorld::borrow_workspace() const {
  {
    std::lock_guard<std::mutex> lock(impl_->pool_mutex);
    if (!impl_->pool.empty()) {
      auto ws = std::move(impl_->pool.back());
      impl_->pool.pop_back();
      return PooledWorkspace(*this, std::move(ws));
    }
  }
  return PooledWorkspace(*this, make_workspace());
}

bool CollisionWorld::is_valid(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  auto ws = borrow_workspace();
  return is_valid(q, *ws);
}

bool CollisionWorld::is_valid(const Eigen::Ref<const Eigen::VectorXd>& q, CollisionWorkspace& ws) const {
  robot_->check_configuration(q);
  return is_valid_unchecked(q, ws);
}

void CollisionWorld::check_rows(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* within_limits) const {
  if (Q.cols() != robot_->dof()) {
    throw std::invalid_argument("configurations have " + std::to_string(Q.cols()) + " columns, expected " +
                                std::to_string(robot_->dof()));
  }
  Eigen::VectorXd q(robot_->dof());
  for (Eigen::Index i = 0; i < Q.rows(); ++i) {
    q = Q.row(i).transpose();
    try {
      robot_->check_configuration(q);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument("row " + std::to_string(i) + ": " + error.what());
    }
    within_limits[i] = robot_->within_limits(q);
  }
}

void CollisionWorld::is_valid_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* out) const {
  // Every row's size, numbers and limits first; then the rows within the limits batch_cull::kLanes
  // at a time through the batch culls, and those they do not prove free one by one.
  check_rows(Q, out);
  std::vector<Eigen::Index> within;
  for (Eigen::Index i = 0; i < Q.rows(); ++i) {
    if (out[i]) within.push_back(i);
  }
  auto ws = borrow_workspace();
  const int dof = robot_->dof();
  const auto fill = [&](std::size_t k, double* row) { Eigen::Map<Eigen::RowVectorXd>(row, dof) = Q.row(within[k]); };
  for (std::size_t first = 0; first < within.size(); first += batch_cull::kLanes) {
    const int lanes = fill_lanes(first, within.size(), dof, fill, (*ws).batch);
    const batch_cull::Verdicts settled = impl_->settle_unless_paused(settings_, *ws, lanes, false);
    for (int l = 0; l < lanes; ++l) {
      const bool is_free = !(settled.colliding >> l & 1u) &&
                           ((settled.free >> l & 1u) || !impl_->collides(*robot_, settings_, lane_state((*ws).batch, l, dof), *ws));
      out[within[first + static_cast<std::size_t>(l)]] = is_free;
    }
  }
}

bool CollisionWorld::is_motion_valid(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                                     double resolution) const {
  auto ws = borrow_workspace();
  return is_motion_valid(a, b, resolution, *ws);
}

bool CollisionWorld::is_motion_valid(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                                     double resolution, CollisionWorkspace& ws) const {
  if (!std::isfinite(resolution) || resolution <= 0.0) {
    throw std::invalid_argument("motion check resolution must be positive and finite, got " + std::to_string(resolution));
  }
  if (!is_valid(a, ws)) return false;  // also checks sizes and NaN
  robot_->check_configuration(b);
  long long states_checked = 0;
  return is_motion_valid_from_valid(a, b, resolution, ws, states_checked);
}

bool CollisionWorld::is_valid_unchecked(const Eigen::Ref<const Eigen::VectorXd>& q, CollisionWorkspace& ws) const {
  if (!robot_->within_limits(q)) return false;
  return !impl_->collides(*robot_, settings_, q, ws);
}

bool CollisionWorld::is_motion_valid_from_valid(const Eigen::Ref<const Eigen::VectorXd>& a,
                                                const Eigen::Ref<const Eigen::VectorXd>& b, double resolution,
                                                CollisionWorkspace& ws, long long& states_checked) const {
  if (!robot_->within_limits(b)) {
    ++states_checked;
    return false;
  }
  const double* from = a.data();
  const double* to = b.data();
  char valid = 0;
  check_motions(1, &from, &to, resolution, true, ws, states_checked, &valid);
  return valid != 0;
}

bool CollisionWorld::is_motion_valid_between_valid(const Eigen::Ref<const Eigen::VectorXd>& a,
                                                   const Eigen::Ref<const Eigen::VectorXd>& b, double resolution,
                                                   CollisionWorkspace& ws, long long& states_checked) const {
  const double* from = a.data();
  const double* to = b.data();
  char valid = 0;
  check_motions(1, &from, &to, resolution, false, ws, states_checked, &valid);
  return valid != 0;
}

void CollisionWorld::motions_valid_between_valid(std::size_t count, const double* const* from, const double* const* to,
                                                 double resolution, CollisionWorkspace& ws, long long& states_checked,
                                                 char* valid) const {
  check_motions(count, from, to, resolution, false, ws, states_checked, valid);
}

void CollisionWorld::check_motions(std::size_t count, const double* const* from, const double* const* to, double resolution,
                                   bool ends_unknown, CollisionWorkspace& ws, long long& states_checked, char* valid) const {
  const int dof = robot_->dof();
  std::vector<MotionCursor>& cursors = ws.cursors;
  cursors.clear();
  for (std::size_t m = 0; m < count; ++m) {
    const Eigen::Map<const Eigen::VectorXd> a(from[m], dof), b(to[m], dof);
    cursors.emplace_back(static_cast<long long>(std::ceil((b - a).norm() / resolution)), ends_unknown);
    valid[m] = 1;
  }
  // State i of motion m: the end itself for i = n, not a + (b − a) · 1, which can round to another.
  const auto state_of = [&](std::size_t m, long long i, double* row) {
    if (i == cursors[m].n) {
      std::copy_n(to[m], dof, row);
      return;
    }
    const double t = static_cast<double>(i) / static_cast<double>(cursors[m].n);
    for (int d = 0; d < dof; ++d) row[d] = from[m][d] + (to[m][d] - from[m][d]) * t;
  };
  // The motions' states side by side through the batch culls, batch_cull::kLanes at a time: the
  // first of each motion, then the second of each still valid, and so on. A motion that collides
  // near its middle (most of a planner's candidate parents and rewires in a cluttered scene) then
  // costs a lane, not a call; a call that holds one motion's states alone stops at its first
  // proven contact. The states they leave unsettled are checked one by one after them all: a
  // contact proven later in a motion spares those (far dearer) checks.
  ws.unsettled.clear();
  // live: the motions with states left in this round, in order; the next to take a state from is live[next].
  std::vector<std::size_t>& live = ws.live;
  live.clear();
  for (std::size_t m = 0; m < count; ++m) {
    if (!cursors[m].done()) live.push_back(m);
  }
  std::size_t next = 0;
  std::size_t motion_of[batch_cull::kLanes];
  long long state_of_lane[batch_cull::kLanes];
  while (true) {
    int lanes = 0;
    while (lanes < batch_cull::kLanes && !live.empty()) {
      if (next == live.size()) {  // the round's last: on to the next, without those done
        std::erase_if(live, [&](std::size_t m) { return !valid[m] || cursors[m].done(); });
        next = 0;
        continue;
      }
      const std::size_t m = live[next++];
      if (!valid[m]) continue;
      state_of_lane[lanes] = cursors[m].take();
      state_of(m, state_of_lane[lanes], ws.batch.data() + lanes * dof);
      motion_of[lanes++] = m;
    }
    if (lanes == 0) break;
    for (int l = lanes; l < batch_cull::kLanes; ++l) std::copy_n(ws.batch.data() + (lanes - 1) * dof, dof, ws.batch.data() + l * dof);
    const bool one_motion = std::all_of(motion_of, motion_of + lanes, [&](std::size_t m) { return m == motion_of[0]; });
    const batch_cull::Verdicts settled = impl_->settle_unless_paused(settings_, ws, lanes, one_motion);
    // States proven in contact first: each ends its motion.
    for (int l = 0; l < lanes; ++l) {
      if ((settled.colliding >> l & 1u) && valid[motion_of[l]]) {
        valid[motion_of[l]] = 0;
        ++states_checked;
      }
    }
    for (int l = 0; l < lanes; ++l) {
      if (!valid[motion_of[l]]) continue;
      if (settled.free >> l & 1u) {
        ++states_checked;
      } else {
        ws.unsettled.emplace_back(motion_of[l], state_of_lane[l]);
      }
    }
  }
  for (const auto& [m, state] : ws.unsettled) {
    if (!valid[m]) continue;
    ++states_checked;
    state_of(m, state, ws.batch.data());
    if (impl_->collides(*robot_, settings_, lane_state(ws.batch, 0, dof), ws)) valid[m] = 0;
  }
}

void CollisionWorld::settle_rows(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* free, bool* colliding) const {
  check_rows(Q, free);
  for (Eigen::Index i = 0; i < Q.rows(); ++i) {
    if (!free[i]) throw std::invalid_argument("row " + std::to_string(i) + ": outside the joint limits");
  }
  auto ws = borrow_workspace();
  const int dof = robot_->dof();
  const auto rows = static_cast<std::size_t>(Q.rows());
  const auto fill = [&](std::size_t k, double* row) { Eigen::Map<Eigen::RowVectorXd>(row, dof) = Q.row(static_cast<Eigen::Index>(k)); };
  for (std::size_t first = 0; first < rows; first += batch_cull::kLanes) {
    const int lanes = fill_lanes(first, rows, dof, fill, (*ws).batch);
    const batch_cull::Verdicts settled = impl_->settle(settings_, *ws, false);
    for (int l = 0; l < lanes; ++l) {
      free[first + static_cast<std::size_t>(l)] = settled.free >> l & 1u;
      if (colliding) colliding[first + static_cast<std::size_t>(l)] = settled.colliding >> l & 1u;
    }
  }
}

void CollisionWorld::proven_free_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* out) const {
  settle_rows(Q, out, nullptr);
}

void CollisionWorld::proven_colliding_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* out) const {
  std::vector<char> within(static_cast<std::size_t>(Q.rows()));
  settle_rows(Q, reinterpret_cast<bool*>(within.data()), out);
}

std::vector<std::string> CollisionWorld::available_batch_kernels() {
  int count = 0;
  const char* const* names = batch_cull::available(&count);
  return simd::as_strings(names, count);
}

void CollisionWorld::use_batch_kernel(const std::string& name) {
  const batch_cull::Settle kernel = batch_cull::find(name.c_str());
  if (!kernel) simd::throw_unknown_kernel("CollisionWorld: no batch kernel", name, available_batch_kernels());
  impl_->settle_kernel = kernel;
}

CollisionReport CollisionWorld::report(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  robot_->check_configuration(q);
  auto ws = borrow_workspace();
  CollisionReport report;
  report.within_limits = robot_->within_limits(q);
  impl_->pose_robot(*robot_, q, *ws);
  const auto& links = robot_->links();
  std::set<std::pair<std::string, std::string>> robot_obstacle, self;
  fcl::CollisionRequestd request;
  for (std::size_t i = 0; i < impl_->robot_shapes.size(); ++i) {
    for (const auto& [name, obstacle] : impl_->obstacles) {
      fcl::CollisionResultd result;
      fcl::collide((*ws).objects[i].get(), obstacle.object.get(), request, result);
      if (result.isCollision()) robot_obstacle.insert({links[impl_->robot_shapes[i].link].name, name});
    }
  }
  if (settings_.self_collision) {
    for (const auto& [a, b] : impl_->self_shape_pairs) {
      fcl::CollisionResultd result;
      fcl::collide((*ws).objects[a].get(), (*ws).objects[b].get(), request, result);
      if (result.isCollision()) {
        self.insert({links[impl_->robot_shapes[a].link].name, links[impl_->robot_shapes[b].link].name});
      }
    }
  }
  report.robot_obstacle.assign(robot_obstacle.begin(), robot_obstacle.end());
  report.self.assign(self.begin(), self.end());
  return report;
}

ClearanceResult CollisionWorld::clearance(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  auto ws = borrow_workspace();
  return clearance(q, *ws);
}

ClearanceResult CollisionWorld::clearance(const Eigen::Ref<const Eigen::VectorXd>& q, CollisionWorkspace& ws) const {
  robot_->check_configuration(q);
  impl_->pose_robot(*robot_, q, ws);
  ClearanceResult best;
  best.distance = std::numeric_limits<double>::infinity();
  fcl::DistanceRequestd request;
  for (std::size_t i = 0; i < impl_->robot_shapes.size(); ++i) {
    for (const auto& [name, obstacle] : impl_->obstacles) {
      // FCL's distance is unreliable for penetrating pairs, so overlap is settled by collide().
      if (ws.objects[i]->getAABB().overlap(obstacle.object->getAABB())) {
        fcl::CollisionResultd contact;
        fcl::collide(ws.objects[i].get(), obstacle.object.get(), fcl::CollisionRequestd(), contact);
        if (contact.isCollision()) return {0.0, robot_->links()[impl_->robot_shapes[i].link].name, name};
      }
      fcl::DistanceResultd result;
      fcl::distance(ws.objects[i].get(), obstacle.object.get(), request, result);
      const double distance = std::max(0.0, result.min_distance);
      if (distance < best.distance) {
        best = {distance, robot_->links()[impl_->robot_shapes[i].link].name, name};
      }
    }
  }
  return best;
}

}  // namespace advplan
