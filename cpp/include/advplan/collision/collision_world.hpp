#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "advplan/model/geometry.hpp"
#include "advplan/model/robot_model.hpp"

namespace advplan {

struct CollisionSettings {
  /// Check the robot against itself (pairs that are adjacent, rigidly attached or disabled by the
  /// SRDF are skipped).
  bool self_collision = true;
  /// Rule out pairs of shapes that are apart by bounding volumes (a capsule around each shape, the
  /// box itself for box obstacles) before FCL sees them: the same answers, several times faster.
  /// Off: every shape is posed and FCL's broadphase sees every pair (the reference in tests).
  bool bounding_volumes = true;
};

/// Per-thread state of collision checking (FK poses, posed FCL objects). Opaque: FCL stays in src/.
class CollisionWorkspace;
struct CollisionWorkspaceDeleter {
  void operator()(CollisionWorkspace* ws) const;
};
using CollisionWorkspacePtr = std::unique_ptr<CollisionWorkspace, CollisionWorkspaceDeleter>;

/// What one configuration touches; names, for people.
struct CollisionReport {
  bool within_limits = true;
  std::vector<std::pair<std::string, std::string>> robot_obstacle;  ///< (link, obstacle)
  std::vector<std::pair<std::string, std::string>> self;           ///< (link, link)
  bool valid() const { return within_limits && robot_obstacle.empty() && self.empty(); }
};

/// Minimum distance between the robot and the obstacles, and who is closest.
struct ClearanceResult {
  double distance = 0.0;  ///< metres; 0 when touching or penetrating; +inf with no obstacles
  std::string link;
  std::string obstacle;
};

/// The robot's collision geometry (from its URDF) among named obstacles, through FCL.
///
/// Queries (is_valid, …) are const and safe to call from many threads at once, each thread with
/// its own CollisionWorkspace or through the overloads that borrow one from an internal pool.
/// Adding, moving or removing obstacles must not overlap with queries.
class CollisionWorld {
 public:
  explicit CollisionWorld(std::shared_ptr<const RobotModel> robot, CollisionSettings settings = {});
  ~CollisionWorld();
  CollisionWorld(const CollisionWorld&) = delete;
  CollisionWorld& operator=(const CollisionWorld&) = delete;

  const RobotModel& robot() const { return *robot_; }
  const std::shared_ptr<const RobotModel>& robot_ptr() const { return robot_; }
  const CollisionSettings& settings() const { return settings_; }

  /// Obstacles, placed by T_world_obstacle (the world frame is the robot's model frame).
  /// Throws std::invalid_argument for a duplicate or unknown name or a non-rigid pose.
  void add_obstacle(const std::string& name, const Shape& shape, const Eigen::Isometry3d& T_world_obstacle);
  void move_obstacle(const std::string& name, const Eigen::Isometry3d& T_world_obstacle);
  void remove_obstacle(const std::string& name);
  bool has_obstacle(const std::string& name) const;
  std::vector<std::string> obstacle_names() const;
  Eigen::Isometry3d obstacle_pose(const std::string& name) const;
  const Shape& obstacle_shape(const std::string& name) const;

  /// Self-collision pairs that are checked, as link indices.
  const std::vector<std::pair<int, int>>& self_collision_link_pairs() const { return self_link_pairs_; }

  CollisionWorkspacePtr make_workspace() const;

  /// Within the joint limits and free of collision. Checks q (size, finite).
  bool is_valid(const Eigen::Ref<const Eigen::VectorXd>& q) const;
  bool is_valid(const Eigen::Ref<const Eigen::VectorXd>& q, CollisionWorkspace& ws) const;
  /// Validity of each row of Q (N × dof) into out (N entries).
  void is_valid_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* out) const;

  /// The straight joint-space motion a → b, checked at states spaced at most `resolution` apart
  /// in the Euclidean joint-space norm (radians, metres for prismatic joints), both ends
  /// included, midpoints first so that a collision is found early.
  bool is_motion_valid(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                       double resolution) const;
  bool is_motion_valid(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                       double resolution, CollisionWorkspace& ws) const;

  /// For planners: as is_motion_valid, but `a` is known to be valid and both are known to be
  /// well-formed, so neither is checked again; adds the number of states checked to `states_checked`.
  bool is_motion_valid_from_valid(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                                  double resolution, CollisionWorkspace& ws, long long& states_checked) const;
  /// As is_motion_valid_from_valid, but `b` is known to be valid too (e.g. both are tree nodes): only
  /// the states between them are checked.
  bool is_motion_valid_between_valid(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                                     double resolution, CollisionWorkspace& ws, long long& states_checked) const;
  /// The same for `count` motions from[m] → to[m] (dof numbers each) at once: valid[m] ← whether
  /// motion m is valid, each the verdict is_motion_valid_between_valid gives it. Their states share
  /// the batch culls' calls, so that motions colliding near their middles take a lane each.
  void motions_valid_between_valid(std::size_t count, const double* const* from, const double* const* to, double resolution,
                                   CollisionWorkspace& ws, long long& states_checked, char* valid) const;
  /// For planners: validity of a well-formed q (limits and collisions, no argument checks).
  bool is_valid_unchecked(const Eigen::Ref<const Eigen::VectorXd>& q, CollisionWorkspace& ws) const;

  /// What the bounding volumes alone prove of each row of Q (N × dof, within the limits), several
  /// rows at a time in SIMD lanes (the fast path of is_valid_batch and of motion checks, before
  /// their one-state check): true, free; false proves nothing.
  void proven_free_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* out) const;
  /// The same culls' other verdict: true, in collision (a shape's inner capsule reaches a tenth of
  /// a millimetre into an obstacle, a contact FCL reports too); false proves nothing.
  void proven_colliding_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* out) const;
  /// The variants of those batch culls this CPU runs, fastest first, and a choice among them (the
  /// fastest unless chosen; for tests and benchmarks; not while queries run).
  static std::vector<std::string> available_batch_kernels();
  void use_batch_kernel(const std::string& name);

  /// Every contact of configuration q (limits, robot–obstacle, self), by name.
  CollisionReport report(const Eigen::Ref<const Eigen::VectorXd>& q) const;

  /// Minimum distance from the robot to any obstacle (self-distance is not included).
  ClearanceResult clearance(const Eigen::Ref<const Eigen::VectorXd>& q) const;
  ClearanceResult clearance(const Eigen::Ref<const Eigen::VectorXd>& q, CollisionWorkspace& ws) const;

 private:
  struct Impl;
  class PooledWorkspace;
  PooledWorkspace borrow_workspace() const;
  /// Q's column count and every row's numbers (errors name the row); within_limits[i] ← whether
  /// row i is within the joint limits.
  void check_rows(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* within_limits) const;
  /// The motions' verdicts (motions_valid_between_valid); with ends_unknown, each end `to` (within
  /// the limits) is checked too, first, beside the motion's first states.
  void check_motions(std::size_t count, const double* const* from, const double* const* to, double resolution,
                     bool ends_unknown, CollisionWorkspace& ws, long long& states_checked, char* valid) const;
  /// What the batch culls settle of Q's rows: free (which first takes each row's limits check) and,
  /// unless null, colliding; rows named on bad input.
  void settle_rows(const Eigen::Ref<const Eigen::MatrixXd>& Q, bool* free, bool* colliding) const;

  std::shared_ptr<const RobotModel> robot_;
  CollisionSettings settings_;
  std::unique_ptr<Impl> impl_;
  std::vector<std::pair<int, int>> self_link_pairs_;
};

}  // namespace advplan
