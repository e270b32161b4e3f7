// Compiled once per variant (CMake sets ADVPLAN_CULL_VARIANT and the matching -march); see
// batch_cull.hpp. Nothing here may be an inline function or template shared with other
// translation units (the linker would keep one copy, perhaps one built for a wider vector unit
// than the CPU has), so no Eigen and no std:: templates: GCC's vector types carry the lanes, and
// everything else is in this file's anonymous namespace.
#include <cstdint>

#include "collision/batch_cull.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#if !defined(ADVPLAN_CULL_VARIANT)
#error "ADVPLAN_CULL_VARIANT must name the variant (v2, v3 or generic)"
#endif

namespace advplan::batch_cull::ADVPLAN_CULL_VARIANT {

namespace {

/// One number per state; comparisons give masks (all bits set: true).
typedef Real V __attribute__((vector_size(kLanes * sizeof(Real))));
using Mask = decltype(V{} < V{});
/// Half the states in doubles (their joints' sines and cosines), and in floats.
typedef double Half __attribute__((vector_size(kLanes / 2 * sizeof(double))));
typedef Real HalfV __attribute__((vector_size(kLanes / 2 * sizeof(Real))));

V splat(Real x) { return V{} + x; }
/// Bit l: lane l of m (whole-vector sign moves: reading lanes one by one cost a third of the time).
unsigned bits(Mask m) {
#if defined(__AVX__)
  return static_cast<unsigned>(_mm256_movemask_ps(reinterpret_cast<__m256>(m)));
#elif defined(__SSE2__)
  const __m128 low = reinterpret_cast<__m128>(__builtin_shufflevector(m, m, 0, 1, 2, 3));
  const __m128 high = reinterpret_cast<__m128>(__builtin_shufflevector(m, m, 4, 5, 6, 7));
  return static_cast<unsigned>(_mm_movemask_ps(low) | _mm_movemask_ps(high) << 4);
#else
  unsigned out = 0;
  for (int l = 0; l < kLanes; ++l) out |= m[l] ? 1u << l : 0u;
  return out;
#endif
}
bool any(Mask m) { return bits(m) != 0; }
bool all(Mask m) { return bits(m) == (1u << kLanes) - 1; }
V min(V a, V b) { return a < b ? a : b; }
V max(V a, V b) { return a > b ? a : b; }
V clamp01(V x) { return min(max(x, splat(0.0)), splat(1.0)); }
/// |x| by clearing the sign bits: one instruction where x < 0 ? −x : x took three (it differs only
/// in giving +0 for −0).
V abs(V x) {
  using Bits = decltype(x < x);
  return reinterpret_cast<V>(reinterpret_cast<Bits>(x) & ~(Bits{} + static_cast<int>(0x80000000u)));
}

struct Point {
  V x[3];
};
struct Pose {
  V r[9];  ///< row by row
  V p[3];
};

V dot(const Point& a, const Point& b) { return a.x[0] * b.x[0] + a.x[1] * b.x[1] + a.x[2] * b.x[2]; }
Point minus(const Point& a, const Point& b) { return {{a.x[0] - b.x[0], a.x[1] - b.x[1], a.x[2] - b.x[2]}}; }
Point constant(const Real* c) { return {{splat(c[0]), splat(c[1]), splat(c[2])}}; }

/// T · c for a point c given in T's frame.
[[gnu::always_inline]] inline Point transform(const Pose& T, const Real* c) {
  Point out;
  for (int i = 0; i < 3; ++i) out.x[i] = T.r[3 * i] * c[0] + T.r[3 * i + 1] * c[1] + T.r[3 * i + 2] * c[2] + T.p[i];
  return out;
}

/// (sin x, cos x): x less the nearest multiple of π/2 (in two parts, so the reduction is exact
/// to far below a double's precision for joint angles), then fdlibm's polynomials on [−π/4, π/4].
/// Within a few ulps of libm, in doubles: far below the float lanes they are rounded into.
[[gnu::always_inline]] inline void sincos(Half x, Half& s, Half& c) {
  const double shifter = 6755399441055744.0;  // 1.5 · 2^52: adding it rounds to an integer
  const Half n = (x * 0.63661977236758134308 + shifter) - shifter;
  const Half r = (x - n * 1.57079632673412561417e+00) - n * 6.07710050650619224932e-11;
  const Half z = r * r;
  const Half sin_r = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const Half cos_r = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  const Half quadrant = n - 4.0 * ((n * 0.25 - 0.375 + shifter) - shifter);  // n mod 4: 0, 1, 2, 3
  s = quadrant == 0.0 ? sin_r : quadrant == 1.0 ? cos_r : quadrant == 2.0 ? -sin_r : -cos_r;
  c = quadrant == 0.0 ? cos_r : quadrant == 1.0 ? -sin_r : quadrant == 2.0 ? -cos_r : sin_r;
}

/// Two halves' numbers in one vector of floats, lanes 0 … kLanes/2 − 1 from `low`.
V join(Half low, Half high) {
  const HalfV a = __builtin_convertvector(low, HalfV), b = __builtin_convertvector(high, HalfV);
  return __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7);
}

/// Every link's pose, as RobotModel::forward_kinematics_unchecked computes it (up to rounding).
/// sin_q, cos_q: of each state's joints (dof each), computed first, side by side, so their long
/// polynomials overlap instead of waiting for each link's pose.
void forward_kinematics(const Model& m, const V* q_of, const V* sin_q, const V* cos_q, Pose* poses) {
  for (int i = 0; i < 9; ++i) poses[0].r[i] = splat(i % 4 == 0 ? 1.0 : 0.0);
  for (int i = 0; i < 3; ++i) poses[0].p[i] = splat(0.0);
  for (int link = 1; link < m.num_links; ++link) {
    const Pose& P = poses[m.parent[link]];
    Pose& T = poses[link];
    const Real* o = m.origin + 12 * link;
    const int rotation = m.origin_rotates[link];
    if (rotation == kSignedPermutation) {  // the general products below, by exact 0 and ±1: the same numbers
      const int* from = m.origin_permutation + 3 * link;
      const Real* sign = m.origin_sign + 3 * link;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) T.r[3 * i + j] = sign[j] * P.r[3 * i + from[j]];
      }
    } else {
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          T.r[3 * i + j] = rotation == kGeneral ? P.r[3 * i] * o[j] + P.r[3 * i + 1] * o[3 + j] + P.r[3 * i + 2] * o[6 + j] : P.r[3 * i + j];
        }
      }
    }
    for (int i = 0; i < 3; ++i) T.p[i] = P.r[3 * i] * o[9] + P.r[3 * i + 1] * o[10] + P.r[3 * i + 2] * o[11] + P.p[i];
    const int kind = m.joint_kind[link];
    if (kind == kFixed) continue;
    const int index = m.active[link];  // into the state, or −1
    const Real* u = m.axis + 3 * link;
    if (kind == kPrismatic) {
      const V q = index >= 0 ? q_of[index] : splat(m.held[link]);
      for (int i = 0; i < 3; ++i) T.p[i] += q * (T.r[3 * i] * u[0] + T.r[3 * i + 1] * u[1] + T.r[3 * i + 2] * u[2]);
      continue;
    }
    V s, c;
    if (index >= 0) {
      s = sin_q[index];
      c = cos_q[index];
    } else {
      Half held_sin, held_cos;
      sincos(Half{} + m.held[link], held_sin, held_cos);
      s = join(held_sin, held_sin);
      c = join(held_cos, held_cos);
    }
    if (kind == kRevoluteAboutCoordinateAxis) {
      // Rotate the two other columns in place.
      s *= m.axis_sign[link];
      const int a = m.axis_others[2 * link], b = m.axis_others[2 * link + 1];
      for (int i = 0; i < 3; ++i) {
        const V col_a = T.r[3 * i + a], col_b = T.r[3 * i + b];
        T.r[3 * i + a] = c * col_a + s * col_b;
        T.r[3 * i + b] = c * col_b - s * col_a;
      }
    } else {  // R ← R · (c I + s [u]× + (1 − c) u uᵀ)
      const V k = 1.0 - c;
      V rot[9];
      const Real cross[9] = {0, -u[2], u[1], u[2], 0, -u[0], -u[1], u[0], 0};
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) rot[3 * i + j] = (i == j ? c : splat(0.0)) + s * cross[3 * i + j] + k * (u[i] * u[j]);
      }
      V row[3];
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) row[j] = T.r[3 * i] * rot[j] + T.r[3 * i + 1] * rot[3 + j] + T.r[3 * i + 2] * rot[6 + j];
        for (int j = 0; j < 3; ++j) T.r[3 * i + j] = row[j];
      }
    }
  }
}

/// Squared distance from p to the segment a → b (bounding_volumes.hpp's, lane by lane).
[[gnu::always_inline]] inline V point_segment_distance_squared(const Point& p, const Point& a, const Point& b) {
  const Point d = minus(b, a);
  const V length2 = dot(d, d);
  const V t = length2 > 0.0 ? clamp01(dot(minus(p, a), d) / length2) : splat(0.0);
  V sum = splat(0.0);
  for (int i = 0; i < 3; ++i) {
    const V e = a.x[i] + t * d.x[i] - p.x[i];
    sum += e * e;
  }
  return sum;
}

/// Points p0 + s (p1 − p0) and q0 + t (q1 − q0), s, t in [0, 1], from the clamped minimisation of
/// their distance (bounding_volumes.hpp's segment_distance_lower_bound_squared; neither segment of
/// length 0): their squared distance, and the lanes in which it is the segments' distance up to
/// rounding (not nearly parallel). In every lane it is the distance of two points of the segments.
struct Closest {
  V distance2;
  Mask well_posed;
};
[[gnu::always_inline]] inline Closest closest_points(const Point& p0, const Point& p1, const Point& q0, const Point& q1) {
  const Point d1 = minus(p1, p0), d2 = minus(q1, q0), r = minus(p0, q0);
  const V a = dot(d1, d1), e = dot(d2, d2), b = dot(d1, d2), c = dot(d1, r), f = dot(d2, r);
  const V denominator = a * e - b * b;
  V s = clamp01((b * f - c * e) / denominator);
  V t = (b * s + f) / e;
  const Mask below = t < 0.0, above = t > 1.0;
  s = below ? clamp01(-c / a) : above ? clamp01((b - c) / a) : s;
  t = below ? splat(0.0) : above ? splat(1.0) : t;
  V sum = splat(0.0);
  for (int i = 0; i < 3; ++i) {
    const V g = p0.x[i] + s * d1.x[i] - (q0.x[i] + t * d2.x[i]);
    sum += g * g;
  }
  // Well posed: sin² of the angle between them above kParallel. The denominator's rounding, a few
  // float epsilons of a · e, then moves s by so little that the distance moves by far less than
  // the margin (it is stationary in s at the minimum, so its error is the square of s's).
  constexpr Real kParallel = 1e-4f;
  return {sum, denominator > kParallel * a * e};
}

/// Segments p0 → p1 and q0 → q1 (neither of length 0) are more than `reach` apart. Nearly parallel
/// lanes, where the minimisation loses its precision, are not ruled out here (the one-state check
/// has the bound for them).
[[gnu::always_inline]] inline Mask segments_apart(const Point& p0, const Point& p1, const Point& q0, const Point& q1, V reach) {
  const Closest closest = closest_points(p0, p1, q0, q1);
  return closest.well_posed & (closest.distance2 > reach * reach);
}

struct Capsule {
  Point a, b;
  Real radius, half_length;
};

/// Lanes in which a pair is apart, and lanes in which it is proven in contact.
struct Verdict {
  Mask apart, touching;
};

Capsule constant_capsule(const Real* c) { return {constant(c), constant(c + 3), c[6], c[7]}; }

/// Two capsules are apart with `margin` to spare (bounding_volumes.hpp's capsules_apart).
[[gnu::always_inline]] inline Mask capsules_apart(const Capsule& x, const Capsule& y, Real margin) {
  const Real reach = x.radius + y.radius + margin;
  const Real spheres = reach + x.half_length + y.half_length;
  V centres = splat(0.0);
  for (int i = 0; i < 3; ++i) {
    const V g = (x.a.x[i] + x.b.x[i]) - (y.a.x[i] + y.b.x[i]);
    centres += g * g;
  }
  const Mask far = centres > 4 * spheres * spheres;
  if (all(far) || (x.half_length == 0.0 && y.half_length == 0.0)) return far;
  const V reach2 = splat(reach * reach);
  Mask near_apart;
  if (x.half_length == 0.0) {
    near_apart = point_segment_distance_squared(x.a, y.a, y.b) > reach2;
  } else if (y.half_length == 0.0) {
    near_apart = point_segment_distance_squared(y.a, x.a, x.b) > reach2;
  } else {
    near_apart = segments_apart(x.a, x.b, y.a, y.b, splat(reach));
  }
  return far | near_apart;
}

/// Squared distance from a point in a box's frame to the box.
[[gnu::always_inline]] inline V outside_box_squared(const Point& local, const Real* box) {
  V sum = splat(0.0);
  for (int i = 0; i < 3; ++i) {
    const V outside = max(abs(local.x[i]) - box[12 + i], splat(0.0));
    sum += outside * outside;
  }
  return sum;
}

/// Point p in an obstacle box's frame (box: the world in its frame, 12 numbers). `aligned`: the
/// box's rotation is the identity; its products are then p's coordinates times 1 and 0, exact, so
/// leaving them out gives the same numbers (but for the sign of a zero).
[[gnu::always_inline]] inline Point in_box_frame(const Point& p, const Real* box, bool aligned) {
  Point local;
  for (int i = 0; i < 3; ++i) {
    local.x[i] = aligned ? p.x[i] + box[9 + i] : box[3 * i] * p.x[0] + box[3 * i + 1] * p.x[1] + box[3 * i + 2] * p.x[2] + box[9 + i];
  }
  return local;
}

/// A ball and an obstacle box are apart with `margin` to spare (ball_box_apart).
[[gnu::always_inline]] inline Mask ball_box_apart(const Point& centre, Real radius, const Real* box, bool aligned, Real margin) {
  const Real reach = radius + margin;
  return outside_box_squared(in_box_frame(centre, box, aligned), box) > reach * reach;
}

/// The capsule's segment in an obstacle box's frame: its midpoint c and half of it, e.
[[gnu::always_inline]] inline void in_box_frame(const Capsule& x, const Real* box, bool aligned, Point& c, Point& e) {
  const Point a = in_box_frame(x.a, box, aligned), b = in_box_frame(x.b, box, aligned);
  for (int i = 0; i < 3; ++i) {
    c.x[i] = (a.x[i] + b.x[i]) * 0.5;
    e.x[i] = (b.x[i] - a.x[i]) * 0.5;
  }
}

/// A segment (midpoint c, half e, in a box's frame) swept by a ball of `radius` and the box (half
/// its sides `half`) are apart with `margin` to spare by a separating axis: one of the box's, or
/// the segment's direction crossed with one of them (bounding_volumes.hpp's capsule_box_apart,
/// after its ball test).
[[gnu::always_inline]] inline Mask separated_from_box(const Point& c, const Point& e, const Real* half, Real radius,
                                                      Real margin) {
  const Real reach = radius + margin;
  Mask apart = splat(0.0) != 0.0;
  for (int i = 0; i < 3; ++i) apart |= abs(c.x[i]) - abs(e.x[i]) - half[i] > reach;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    const V gap = abs(c.x[j] * e.x[k] - c.x[k] * e.x[j]) - half[j] * abs(e.x[k]) - half[k] * abs(e.x[j]);
    apart |= (gap > 0.0) & (gap * gap > reach * reach * (e.x[j] * e.x[j] + e.x[k] * e.x[k]));
  }
  return apart;
}

/// The same for an obstacle box (15 numbers: the world in its frame, half its sides).
[[gnu::always_inline]] inline Mask capsule_box_separated(const Capsule& x, const Real* box, bool aligned, Real margin) {
  Point c, e;
  in_box_frame(x, box, aligned, c, e);
  return separated_from_box(c, e, box + 12, x.radius, margin);
}

/// Lanes in which a capsule inside a robot shape reaches `depth` into the box: a ball of it, at
/// an end or the middle, overlaps the box by that much, or its segment meets the box shrunk by it
/// on every side (no separating axis among the six of a segment and a box: exact for these two).
[[gnu::always_inline]] inline Mask capsule_in_box(const Capsule& x, const Real* box, bool aligned, Real depth) {
  Point c, e;
  in_box_frame(x, box, aligned, c, e);
  Mask inside = splat(0.0) != 0.0;
  const Real within = x.radius - depth;
  if (within > 0.0) {
    inside = outside_box_squared(c, box) < within * within;
    if (x.half_length > 0.0) {
      Point end;
      for (int side = -1; side <= 1; side += 2) {
        for (int i = 0; i < 3; ++i) end.x[i] = c.x[i] + static_cast<Real>(side) * e.x[i];
        inside |= outside_box_squared(end, box) < within * within;
      }
    }
  }
  if (x.half_length > 0.0) {
    Mask meets = splat(0.0) == 0.0;
    for (int i = 0; i < 3; ++i) meets &= abs(c.x[i]) <= abs(e.x[i]) + (box[12 + i] - depth);
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3, k = (i + 2) % 3;
      meets &= abs(c.x[j] * e.x[k] - c.x[k] * e.x[j]) <= (box[12 + j] - depth) * abs(e.x[k]) + (box[12 + k] - depth) * abs(e.x[j]);
    }
    inside |= meets;
  }
  return inside;
}

/// Lanes in which two capsules inside two shapes overlap by `depth`: a point of each segment is
/// nearer the other than their radii less depth (any two points bound the distance from above).
[[gnu::always_inline]] inline Mask capsules_overlap(const Capsule& x, const Capsule& y, Real depth) {
  const Real reach = x.radius + y.radius - depth;
  if (reach <= 0.0) return splat(0.0) != 0.0;
  V distance2;
  if (x.half_length == 0.0) {
    distance2 = point_segment_distance_squared(x.a, y.a, y.b);
  } else if (y.half_length == 0.0) {
    distance2 = point_segment_distance_squared(y.a, x.a, x.b);
  } else {
    distance2 = closest_points(x.a, x.b, y.a, y.b).distance2;
  }
  return distance2 < reach * reach;
}

/// The kernel's state: poses, balls' centres, shapes' bounding and inner capsules placed on demand.
struct Batch {
  const Model& m;
  Pose* poses;
  Point* centres;
  Capsule* capsules;
  Capsule* cores;
  double* placed;       ///< per shape: 1 once its capsule is placed for these states
  double* core_placed;  ///< per shape: 1 once its inner capsule is
  Mask* near;           ///< per shape: lanes in which it is not apart from the other link's ball

  static Capsule place(const Pose& T, const Real* c) { return {transform(T, c), transform(T, c + 3), c[6], c[7]}; }

  const Capsule& capsule(int shape) {
    if (!placed[shape]) {
      capsules[shape] = place(poses[m.shape_link[shape]], m.shape_capsule + 8 * shape);
      placed[shape] = 1;
    }
    return capsules[shape];
  }

  const Capsule& core(int shape) {
    if (!core_placed[shape]) {
      cores[shape] = place(poses[m.shape_link[shape]], m.shape_core + 8 * shape);
      core_placed[shape] = 1;
    }
    return cores[shape];
  }

  /// Lanes (of `pending`) in which every shape of ball k is apart from obstacle o, and lanes in
  /// which one of them reaches into it.
  Verdict shapes_against_obstacle(int k, int o, Mask pending) {
    const Capsule obstacle = constant_capsule(m.obstacle_capsule + 8 * o);
    const Capsule obstacle_core = constant_capsule(m.obstacle_core + 8 * o);
    const bool is_box = m.obstacle_is_box[o];
    const Real* box = m.obstacle_box + 15 * o;
    const bool aligned = m.obstacle_box_aligned[o];
    Mask apart = splat(0.0) == 0.0, touching = splat(0.0) != 0.0;
    for (int i = m.ball_shapes_begin[k]; i < m.ball_shapes_begin[k + 1]; ++i) {
      const int shape = m.ball_shapes[i];
      const Capsule& x = capsule(shape);
      // Against a box, the box itself first (its bounding capsule is loose), then that capsule.
      Mask shape_apart = splat(0.0) != 0.0;
      if (is_box) {
        Point middle;
        for (int d = 0; d < 3; ++d) middle.x[d] = (x.a.x[d] + x.b.x[d]) / 2;
        shape_apart = ball_box_apart(middle, x.radius + x.half_length, box, aligned, m.margin);
        if (x.half_length > 0.0 && !all(shape_apart | ~pending)) shape_apart |= capsule_box_separated(x, box, aligned, m.margin);
      }
      if (!all(shape_apart | ~pending)) shape_apart |= capsules_apart(x, obstacle, m.margin);
      apart &= shape_apart;
      // Where it is not apart, perhaps it is clearly in: its inner capsule against the box or the
      // obstacle's inner capsule.
      const Mask unsettled = pending & ~shape_apart & ~touching;
      if (any(unsettled) && m.shape_core[8 * shape + 6] > 0.0 && (is_box || obstacle_core.radius > 0.0)) {
        const Capsule& inner = core(shape);
        touching |= unsettled & (is_box ? capsule_in_box(inner, box, aligned, m.proof_margin)
                                        : capsules_overlap(inner, obstacle_core, m.proof_margin));
      }
      // Done once no lane of `pending` could still be apart or still be proven in contact.
      if (!any(pending & (apart | ~touching))) break;
    }
    return {apart, touching};
  }

  /// Lanes in which ball k is apart from obstacle o, by its ball when it holds several shapes.
  Mask ball_apart_from_obstacle(int k, int o) {
    const Point& centre = centres[k];
    const Real radius = m.ball_radius[k];
    if (m.obstacle_is_box[o]) return ball_box_apart(centre, radius, m.obstacle_box + 15 * o, m.obstacle_box_aligned[o], m.margin);
    const Real* c = m.obstacle_capsule + 8 * o;
    const Real reach = radius + c[6] + m.margin;
    return point_segment_distance_squared(centre, constant(c), constant(c + 3)) > reach * reach;
  }

  /// Lanes in which shape x's bounding capsule is apart from robot shape `box`, a box, itself:
  /// the capsule taken into the box's frame through its link's pose, then the ball about its
  /// midpoint and the separating axes, as against an obstacle box.
  Mask apart_from_robot_box(int x_shape, int box_shape) {
    const Capsule& x = capsule(x_shape);
    const Pose& T = poses[m.shape_link[box_shape]];
    const Real* box = m.shape_box + 15 * box_shape;
    Point ends[2];
    for (int n = 0; n < 2; ++n) {
      const Point& p = n == 0 ? x.a : x.b;
      V g[3], link[3];
      for (int i = 0; i < 3; ++i) g[i] = p.x[i] - T.p[i];
      for (int j = 0; j < 3; ++j) link[j] = T.r[j] * g[0] + T.r[3 + j] * g[1] + T.r[6 + j] * g[2];  // Rᵀ g
      for (int i = 0; i < 3; ++i) ends[n].x[i] = box[3 * i] * link[0] + box[3 * i + 1] * link[1] + box[3 * i + 2] * link[2] + box[9 + i];
    }
    Point c, e;
    for (int i = 0; i < 3; ++i) {
      c.x[i] = (ends[0].x[i] + ends[1].x[i]) * 0.5;
      e.x[i] = (ends[1].x[i] - ends[0].x[i]) * 0.5;
    }
    const Real reach = x.radius + x.half_length + m.margin;
    return (outside_box_squared(c, box) > reach * reach) | separated_from_box(c, e, box + 12, x.radius, m.margin);
  }

  /// Lanes in which the shapes of ball a and ball b are all apart (only those of `pending` asked):
  /// the two balls, then each shape against the other link's ball, then the pairs of shapes that
  /// are both near the other's ball (a box also as itself). (Self-collision pairs are whole links:
  /// every shape of one against every shape of the other.) No contacts are proven here: looking
  /// for them cost more than the one-state checks it saved (measured on the arm, whose colliding
  /// states are mostly self-collisions, and on the primitive Panda).
  Mask links_apart(int a, int b, Mask pending) {
    const int a0 = m.ball_shapes_begin[a], a1 = m.ball_shapes_begin[a + 1];
    const int b0 = m.ball_shapes_begin[b], b1 = m.ball_shapes_begin[b + 1];
    const Mask everywhere = splat(0.0) == 0.0;
    Mask apart = splat(0.0) != 0.0;
    if ((a1 - a0) * (b1 - b0) > 1) {  // a single pair of shapes: their own test is tighter
      const Point g = minus(centres[a], centres[b]);
      const Real reach = m.ball_radius[a] + m.ball_radius[b] + m.margin;
      apart = dot(g, g) > reach * reach;
      pending &= ~apart;
      if (!any(pending)) return everywhere;
    }
    const auto near_ball = [&](int shape, int ball) -> Mask {
      const Capsule& x = capsule(shape);
      const Real reach = x.radius + m.ball_radius[ball] + m.margin;
      return point_segment_distance_squared(centres[ball], x.a, x.b) <= reach * reach;
    };
    for (int i = a0; i < a1; ++i) near[m.ball_shapes[i]] = b1 - b0 > 1 ? near_ball(m.ball_shapes[i], b) : everywhere;
    for (int i = b0; i < b1; ++i) near[m.ball_shapes[i]] = a1 - a0 > 1 ? near_ball(m.ball_shapes[i], a) : everywhere;
    Mask shapes = everywhere;
    for (int i = a0; i < a1; ++i) {
      const int s = m.ball_shapes[i];
      if (!any(near[s] & pending & shapes)) continue;
      for (int j = b0; j < b1; ++j) {
        const int t = m.ball_shapes[j];
        const Mask both_near = near[s] & near[t];
        if (!any(both_near & pending & shapes)) continue;
        Mask pair_apart = capsules_apart(capsule(s), capsule(t), m.margin) | ~both_near;
        // A box's capsule is loose: against the box itself.
        if (m.shape_is_box[t] && !all(pair_apart | ~pending)) pair_apart |= apart_from_robot_box(s, t);
        if (m.shape_is_box[s] && !all(pair_apart | ~pending)) pair_apart |= apart_from_robot_box(t, s);
        shapes &= pair_apart;
      }
      if (!any(shapes & pending)) break;
    }
    return apart | shapes;
  }
};

static_assert(sizeof(Pose) == 12 * sizeof(V) && sizeof(Point) == 3 * sizeof(V) && sizeof(Capsule) <= 7 * sizeof(V),
              "batch_cull::scratch_size counts 12, 3 and 7 vectors for these");

}  // namespace

// Flattened: every helper above is inlined into this one exported function, so no code built for
// this variant's wider vector unit sits outside it (the wheel keeps no symbols for local functions,
// and test_packaging checks that wide instructions lie only inside the dispatched kernels).
[[gnu::flatten]] Verdicts settle(const Model& m, const double* states, double* scratch, bool first_contact_ends) {
  // The caller's room, aligned for the vectors (scratch_size leaves a vector's worth to spare).
  const auto address = reinterpret_cast<std::uintptr_t>(scratch);
  double* base = reinterpret_cast<double*>((address + sizeof(V) - 1) / sizeof(V) * sizeof(V));
  Pose* poses = reinterpret_cast<Pose*>(base);
  Point* centres = reinterpret_cast<Point*>(poses + m.num_links);
  Capsule* capsules = reinterpret_cast<Capsule*>(centres + m.num_balls);
  Capsule* cores = capsules + m.num_shapes;
  V* q = reinterpret_cast<V*>(cores + m.num_shapes);
  V* sin_q = q + m.dof;
  V* cos_q = sin_q + m.dof;
  Mask* near = reinterpret_cast<Mask*>(cos_q + m.dof);
  double* placed = reinterpret_cast<double*>(near + m.num_shapes);
  double* core_placed = placed + m.num_shapes;
  for (int i = 0; i < 2 * m.num_shapes; ++i) placed[i] = 0;
  Batch batch{m, poses, centres, capsules, cores, placed, core_placed, near};

  static_assert(kLanes == 8, "the states' transposition below is written for eight");
  // The sines' reduction is exact far beyond any joint's range, but not for any double: a lane
  // with a position beyond kMaxPosition (a URDF with absurd limits) is left to the one-state check.
  constexpr Real kMaxPosition = 1e5;
  Mask usable = splat(0.0) == 0.0;
  for (int j = 0; j < m.dof; ++j) {
    // Built in registers: lanes written one by one into memory and read back as a vector stall
    // the load behind the stores. Sines and cosines from the doubles, then rounded.
    const double* s = states + j;
    const int d = m.dof;
    const Half low{s[0], s[d], s[2 * d], s[3 * d]}, high{s[4 * d], s[5 * d], s[6 * d], s[7 * d]};
    Half sin_low, cos_low, sin_high, cos_high;
    sincos(low, sin_low, cos_low);
    sincos(high, sin_high, cos_high);
    q[j] = join(low, high);
    sin_q[j] = join(sin_low, sin_high);
    cos_q[j] = join(cos_low, cos_high);
    usable &= abs(q[j]) < kMaxPosition;
  }
  forward_kinematics(m, q, sin_q, cos_q, poses);
  for (int k = 0; k < m.num_balls; ++k) centres[k] = transform(poses[m.ball_link[k]], m.ball_centre + 3 * k);

  // free: every pair so far apart; touching: a contact proven. The obstacles are looked at for
  // every lane not yet proven in contact (a lane near one obstacle may be deep in another).
  Mask free = usable, touching = splat(0.0) != 0.0;
  for (int k = 0; k < m.num_balls; ++k) {
    const bool one_shape = m.ball_shapes_begin[k + 1] - m.ball_shapes_begin[k] == 1;
    for (int o = 0; o < m.num_obstacles; ++o) {
      // A ball of one shape: that shape's own tests, at least as tight, are next.
      Mask apart = one_shape ? splat(0.0) != 0.0 : batch.ball_apart_from_obstacle(k, o);
      const Mask pending = usable & ~touching & ~apart;
      if (any(pending)) {
        const Verdict shapes = batch.shapes_against_obstacle(k, o, pending);
        apart |= shapes.apart;
        touching |= shapes.touching & pending;
      }
      free &= apart;
      if (any(touching) && first_contact_ends) return {0u, bits(touching)};
      if (!any(usable & ~touching)) return {0u, bits(touching)};
    }
  }
  for (int p = 0; p < m.num_pairs && any(free); ++p) free &= batch.links_apart(m.pair_ball[2 * p], m.pair_ball[2 * p + 1], free);
  return {bits(free), bits(touching)};
}

}  // namespace advplan::batch_cull::ADVPLAN_CULL_VARIANT
