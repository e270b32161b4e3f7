#pragma once

// The bounding-volume culls of collision/bounding_volumes.hpp for kLanes states at once, each
// number a vector lane: forward kinematics, the links' balls and the shapes' capsules against the
// obstacles and against each other. A state every pair of which they rule out is free. A state in
// which a capsule inside a robot shape (inner_capsule) reaches kProofMargin deep into an obstacle
// collides: a contact that deep is one FCL reports. Any other state goes to CollisionWorld's
// one-state check (culls, then FCL), so every answer is the one FCL alone would give — this only
// settles, faster, the states that are clearly free or clearly in collision. It is how VAMP gets
// its rate: neighbouring states of one motion, checked side by side in SIMD lanes.
//
// The lanes hold floats, eight to an AVX2 vector: twice the states per instruction of doubles.
// Their rounding (forward kinematics through every link included) is covered by the margins,
// which CollisionWorld scales with the size of the scene (float_margin below): a state the culls
// call free is free by more than the error, a contact they prove is deeper than it. The joints'
// sines and cosines are computed in doubles, from the states as given.
//
// Compiled once per x86-64 level (v2: SSE4.2, v3: AVX2) and chosen at run time, as the neighbour
// scan (planning/scan_kernels.hpp) is.

#include <cstddef>

namespace advplan::batch_cull {

/// The lanes' numbers, and states per call: one AVX2 vector of them.
using Real = float;
constexpr int kLanes = 8;

/// The culls' margin for a scene no coordinate of which (a robot's link or shape, an obstacle,
/// anywhere in the joint limits) is farther than `extent` from the origin, through a chain of at
/// most `links` links: 64 roundings of a coordinate per link (forward kinematics rounds each
/// pose's numbers a few times per link; tenfold to spare), never below `at_least`.
double float_margin(double extent, int links, double at_least);

/// Joint kinds of Model::joint_kind.
enum JointKind : int { kFixed = 0, kRevoluteAboutCoordinateAxis = 1, kRevolute = 2, kPrismatic = 3 };

/// Rotations of joint origins (Model::origin_rotates): the identity, a signed permutation of the
/// axes (URDF's rpy of quarter turns, stored exactly: entries 0 and ±1), anything else.
enum OriginRotation : int { kIdentity = 0, kGeneral = 1, kSignedPermutation = 2 };

/// A robot among obstacles as flat arrays (CollisionWorld builds it and owns the storage). Poses
/// are 12 numbers: the rotation row by row, then the translation. A capsule is 8: the segment's
/// ends a and b, the radius, half the segment's length.
struct Model {
  int dof = 0;
  /// Links 1 … num_links − 1, each after its parent (link 0, the root, is at the identity).
  int num_links = 0;
  const int* parent = nullptr;
  const int* joint_kind = nullptr;
  const int* active = nullptr;          ///< the joint's index in the state, or −1 (held)
  const double* held = nullptr;         ///< the position of a joint outside the chain
  const Real* origin = nullptr;       ///< 12 per link: the joint frame in the parent link
  const int* origin_rotates = nullptr;  ///< OriginRotation of each link's origin
  /// kSignedPermutation: column j of the origin's rotation is origin_sign[3 · link + j] times axis
  /// origin_permutation[3 · link + j].
  const int* origin_permutation = nullptr;
  const Real* origin_sign = nullptr;
  /// kRevoluteAboutCoordinateAxis, about axis i (0, 1, 2: x, y, z): the other two, (i + 1) % 3 and
  /// (i + 2) % 3, 2 per link.
  const int* axis_others = nullptr;
  const Real* axis_sign = nullptr;    ///< kRevoluteAboutCoordinateAxis: ±1
  const Real* axis = nullptr;         ///< 3 per link: the unit axis in the joint frame
  /// A ball per link with shapes, around all of them (centre in the link frame).
  int num_balls = 0;
  const int* ball_link = nullptr;
  const Real* ball_centre = nullptr;   ///< 3 per ball
  const Real* ball_radius = nullptr;
  const int* ball_shapes_begin = nullptr;  ///< num_balls + 1 offsets into ball_shapes
  const int* ball_shapes = nullptr;        ///< shape indices
  /// The robot's shapes' bounding capsules and inner capsules (radius 0: none), in their links'
  /// frames; a box also as itself (which self-collision culls test the other shape's capsule against).
  int num_shapes = 0;
  const int* shape_link = nullptr;
  const Real* shape_capsule = nullptr;  ///< 8 per shape
  const Real* shape_core = nullptr;     ///< 8 per shape
  const int* shape_is_box = nullptr;
  const Real* shape_box = nullptr;      ///< 15 per shape: the link in a box's frame (12), half its sides (3)
  /// Obstacles: a bounding capsule and an inner capsule in the world frame; a box also as itself
  /// (which proofs use instead of its inner capsule).
  int num_obstacles = 0;
  const int* obstacle_is_box = nullptr;
  const Real* obstacle_capsule = nullptr;  ///< 8 per obstacle
  const Real* obstacle_core = nullptr;     ///< 8 per obstacle
  const Real* obstacle_box = nullptr;      ///< 15 per obstacle: the world in the box's frame (12), half its sides (3)
  const int* obstacle_box_aligned = nullptr;  ///< 1: that frame's rotation is the identity (in Real)
  /// Self-collision: pairs of balls, every shape of one against every shape of the other.
  int num_pairs = 0;
  const int* pair_ball = nullptr;  ///< 2 per pair
  Real margin = 0;                 ///< room a pair must have to be ruled out (float_margin)
  Real proof_margin = 0;           ///< depth a contact must have to be proven
};

/// Room (doubles) a Settle call needs in `scratch`, for `model`.
std::size_t scratch_size(const Model& model);

/// What a call settles, bit l for state l (l < kLanes): `free`, every pair ruled out; `colliding`,
/// a contact proven. A state in neither may or may not collide.
struct Verdicts {
  unsigned free = 0, colliding = 0;
};

/// The verdicts on kLanes states (rows of dof, within the limits). With first_contact_ends, the
/// call returns at the first proven contact (free then 0): enough for a motion, which that ends.
using Settle = Verdicts (*)(const Model& model, const double* states, double* scratch, bool first_contact_ends);

/// Variant names, fastest the CPU can run first ("v3", "v2"; "generic" off x86-64).
const char* const* available(int* count);
/// The kernel of a variant; null for an unknown name or one this CPU cannot run.
Settle find(const char* name);
/// The fastest kernel this CPU runs.
Settle fastest();

#define ADVPLAN_DECLARE_CULL_VARIANT(ns) \
  namespace ns {                         \
  Verdicts settle(const Model& model, const double* states, double* scratch, bool first_contact_ends); \
  }
ADVPLAN_DECLARE_CULL_VARIANT(v2)
ADVPLAN_DECLARE_CULL_VARIANT(v3)
ADVPLAN_DECLARE_CULL_VARIANT(generic)
#undef ADVPLAN_DECLARE_CULL_VARIANT

}  // namespace advplan::batch_cull
