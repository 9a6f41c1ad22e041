// Stepping geometry on the floor (world x-y) [m]: the capture point's support polygon and the
// step choice. C++ twin of wbmc/stepping.py (choose_step, best_swing, stance_and_reach),
// wbmc/support.py (convex_hull, nearest_on_boundary) and wbmc/swing.py (swing_reference),
// the same operations in the same order, so the decisions are Python's. Fixed-size polygons:
// no allocation per tick.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "types.hpp"

namespace wbmc {
namespace stepping {

using Vector2d = Eigen::Vector2d;

constexpr double kG = 9.81;  // [m/s^2] wbmc.stepping.steps.G

// A convex polygon of at most kMaxPoints vertices (two soles' corners).
constexpr int kMaxPoints = 8;
struct Polygon {
  std::array<Vector2d, kMaxPoints> p;
  int n = 0;
};

// One sole on the floor: its centre and 4 corners (+x+y, -x+y, -x-y, +x-y) [m], world x-y.
struct SoleOnFloor {
  Vector2d centre;
  std::array<Vector2d, 4> corners;
};

// The LIP's natural frequency [1/s] for a CoM height z_c [m] (wbmc.stepping.steps.omega_of).
inline double omega_of(double z_c) {
  if (!(std::isfinite(z_c) && z_c > 0.0))
    throw std::invalid_argument("z_c: must be a finite height > 0 m, got " + std::to_string(z_c));
  return std::sqrt(kG / z_c);
}

inline double cross(const Vector2d & o, const Vector2d & a, const Vector2d & b) {
  return (a(0) - o(0)) * (b(1) - o(1)) - (a(1) - o(1)) * (b(0) - o(0));
}

inline double norm2(const Vector2d & a) { return std::sqrt(a(0) * a(0) + a(1) * a(1)); }
inline double dot2(const Vector2d & a, const Vector2d & b) { return a(0) * b(0) + a(1) * b(1); }

// Counter-clockwise convex hull (Andrew's monotone chain) of k <= kMaxPoints points
// (wbmc.stepping.support.convex_hull: duplicates dropped, sorted by (x, y)).
inline void convex_hull(const Vector2d * in, int k, Polygon & hull) {
  std::array<Vector2d, kMaxPoints> pts;
  int m = 0;
  for (int i = 0; i < k; ++i) {
    bool seen = false;
    for (int j = 0; j < m && !seen; ++j) seen = pts[j](0) == in[i](0) && pts[j](1) == in[i](1);
    if (!seen) pts[m++] = in[i];
  }
  std::sort(pts.begin(), pts.begin() + m, [](const Vector2d & a, const Vector2d & b) {
    return a(0) < b(0) || (a(0) == b(0) && a(1) < b(1));
  });
  if (m <= 2) {
    hull.n = m;
    for (int i = 0; i < m; ++i) hull.p[i] = pts[i];
    return;
  }
  std::array<Vector2d, kMaxPoints + 1> lower, upper;
  int nl = 0, nu = 0;
  for (int i = 0; i < m; ++i) {
    while (nl >= 2 && cross(lower[nl - 2], lower[nl - 1], pts[i]) <= 0) --nl;
    lower[nl++] = pts[i];
  }
  for (int i = m - 1; i >= 0; --i) {
    while (nu >= 2 && cross(upper[nu - 2], upper[nu - 1], pts[i]) <= 0) --nu;
    upper[nu++] = pts[i];
  }
  hull.n = 0;
  for (int i = 0; i < nl - 1; ++i) hull.p[hull.n++] = lower[i];
  for (int i = 0; i < nu - 1; ++i) hull.p[hull.n++] = upper[i];
}

// The polygon's half-planes n_i . p >= b_i (inward unit normals; wbmc.stepping.steps.halfplanes).
struct HalfPlanes {
  std::array<Vector2d, kMaxPoints> normal;
  std::array<double, kMaxPoints> offset;
  int n = 0;
};

inline void halfplanes(const Polygon & hull, HalfPlanes & out) {
  out.n = hull.n;
  for (int i = 0; i < hull.n; ++i) {
    const Vector2d & a = hull.p[i];
    const Vector2d & b = hull.p[(i + 1) % hull.n];
    const double ex = b(0) - a(0), ey = b(1) - a(1);
    const double length = std::hypot(ex, ey);
    out.normal[i] = Vector2d(-ey / length, ex / length);
    out.offset[i] = out.normal[i](0) * a(0) + out.normal[i](1) * a(1);
  }
}

// How far inside the feet-in-place region xi is [m] (negative: outside): the least over the
// edges of n.xi - b less the edge's margin, margin + front_margin max(0, -n.heading)
// (wbmc.stepping.steps.region_distance, edge_margins).
inline double region_distance(const HalfPlanes & planes, const Vector2d & xi, double margin,
                              const Vector2d & heading, double front_margin) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < planes.n; ++i) {
    const Vector2d & n = planes.normal[i];
    const double inside = n(0) * xi(0) + n(1) * xi(1) - planes.offset[i];
    const double facing = -(n(0) * heading(0) + n(1) * heading(1));
    best = std::min(best, inside - (margin + front_margin * std::max(0.0, facing)));
  }
  return best;
}

// The point of a convex CCW polygon's boundary nearest to p, and whether p is outside
// (wbmc.stepping.support.nearest_on_boundary).
inline Vector2d nearest_on_boundary(const Vector2d & p, const Polygon & hull, bool & outside) {
  Vector2d best = p;
  double d_min = std::numeric_limits<double>::infinity();
  outside = false;
  for (int i = 0; i < hull.n; ++i) {
    const Vector2d & a = hull.p[i];
    const Vector2d & b = hull.p[(i + 1) % hull.n];
    const Vector2d edge = b - a;
    const double len = norm2(edge);
    const Vector2d normal_in(-edge(1) / len, edge(0) / len);
    const Vector2d pa = p - a;
    outside = outside || dot2(normal_in, pa) < 0;
    const double t = std::min(std::max(dot2(pa, edge) / dot2(edge, edge), 0.0), 1.0);
    const Vector2d q = a + t * edge;
    const double d = norm2(p - q);
    if (d < d_min) {
      best = q;
      d_min = d;
    }
  }
  return best;
}

// The point of a sole (4 corners) nearest to p, p itself inside (nearest_in_rectangle).
inline Vector2d nearest_in_rectangle(const Vector2d & p, const std::array<Vector2d, 4> & corners) {
  Polygon hull;
  convex_hull(corners.data(), 4, hull);
  bool outside = false;
  const Vector2d q = nearest_on_boundary(p, hull, outside);
  return outside ? q : p;
}

// A sole's forward axis (2D unit) from its corners (wbmc.stepping.steps._forward).
inline Vector2d forward(const std::array<Vector2d, 4> & c) {
  const Vector2d fwd = (c[0] + c[3]) - (c[1] + c[2]);
  return fwd / norm2(fwd);
}

// Where the step may land (wbmc.stepping.steps.StepLimits).
struct StepLimits {
  double step_margin, max_step, min_width, max_width, swing_s;  // [m] x4, [s]
};

// Two soles, sole 0 first by name (Python sorts by name where the order matters).
struct Soles {
  std::array<SoleOnFloor, 2> sole;
  std::array<double, 2> side;  // +1 left, -1 right (sole_sides)
};

inline void sole_sides(Soles & s) {
  const Vector2d fwd = forward(s.sole[0].corners) + forward(s.sole[1].corners);
  const Vector2d d = s.sole[0].centre - s.sole[1].centre;
  const double c = fwd(0) * d(1) - fwd(1) * d(0);
  s.side[0] = c >= 0 ? 1.0 : -1.0;
  s.side[1] = -s.side[0];
}

// wbmc.stepping.steps._reachable_extremes: candidates of the largest x . u over the disc cut by the
// no-crossing band (at most 5).
inline int reachable_extremes(const Vector2d & start, double radius, const Vector2d & stance,
                              const Vector2d & lat, double w_min, double w_max,
                              const Vector2d & u, std::array<Vector2d, 5> & out) {
  int k = 0;
  const Vector2d top = start + radius * u;
  const double w_top = dot2(top - stance, lat);
  if (w_min - 1e-12 <= w_top && w_top <= w_max + 1e-12) out[k++] = top;
  const Vector2d tangent(-lat(1), lat(0));
  for (double w : {w_min, w_max}) {
    const Vector2d base = stance + w * lat - start;
    const double b = dot2(base, tangent);
    const double disc = b * b - (dot2(base, base) - radius * radius);
    if (disc < 0.0) continue;
    for (double t : {-b - std::sqrt(disc), -b + std::sqrt(disc)}) out[k++] = start + base + t * tangent;
  }
  return k;
}

// wbmc.stepping.steps.stance_and_reach: (d_s, L_s) for sole `swing` stepping along u from com_xy.
inline void stance_and_reach(int swing, const Vector2d & c, const Vector2d & u, const Soles & s,
                             const StepLimits & lim, double & d_s, double & reach) {
  const SoleOnFloor & st = s.sole[1 - swing];
  const SoleOnFloor & sw = s.sole[swing];
  d_s = -std::numeric_limits<double>::infinity();
  for (const Vector2d & q : st.corners) d_s = std::max(d_s, dot2(q - c, u));
  const Vector2d fwd = forward(st.corners);
  const Vector2d lat = Vector2d(-fwd(1), fwd(0)) * s.side[swing];
  std::array<Vector2d, 5> centres;
  const int k = reachable_extremes(sw.centre, lim.max_step, st.centre, lat, lim.min_width,
                                   lim.max_width, u, centres);
  if (k == 0) {
    reach = 0.0;
    return;
  }
  const double cu = dot2(c, u);
  double far = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < k; ++i) {
    double m = -std::numeric_limits<double>::infinity();
    for (const Vector2d & q : sw.corners) m = std::max(m, dot2(centres[i] + (q - sw.centre), u));
    far = std::max(far, m - cu);
  }
  reach = std::max(0.0, far - d_s);
}

// wbmc.stepping.steps._excursion: the feet's midpoint and the unit direction to xi from it.
inline void excursion(const Vector2d & xi, const Soles & s, Vector2d & mid, Vector2d & u) {
  mid = (s.sole[0].centre + s.sole[1].centre) / 2.0;
  u = xi - mid;
  const double norm = norm2(u);
  u = norm > 1e-9 ? Vector2d(u / norm) : Vector2d(1.0, 0.0);
}

// wbmc.stepping.steps._swing_scores: the sole (0 or 1) whose step catches the most along u, and
// how far past mid it catches [m] (score).
inline int swing_scores(const Vector2d & mid, const Vector2d & u, const Soles & s,
                        const StepLimits & lim, double omega, double t_left, double & score) {
  int best = -1;
  score = -std::numeric_limits<double>::infinity();
  for (int swing = 0; swing < 2; ++swing) {
    double d_s, reach;
    stance_and_reach(swing, mid, u, s, lim, d_s, reach);
    const double sc = d_s + reach * std::exp(-omega * t_left);
    if (sc > score + 1e-9) {
      best = swing;
      score = sc;
    }
  }
  return best;
}

// wbmc.stepping.steps.best_swing: the sole (0 or 1) whose step catches the most.
inline int best_swing(const Vector2d & xi, const Soles & s, const StepLimits & lim, double omega,
                      double t_left) {
  Vector2d mid, u;
  excursion(xi, s, mid, u);
  double score;
  return swing_scores(mid, u, s, lim, omega, t_left, score);
}

// wbmc.stepping.steps.step_gain: how much farther [m] the best step catches than the feet in
// place (the support polygon `hull`) along the capture point's excursion.
inline double step_gain(const Vector2d & xi, const Soles & s, const StepLimits & lim, double omega,
                        const Polygon & hull) {
  Vector2d mid, u;
  excursion(xi, s, mid, u);
  double score;
  swing_scores(mid, u, s, lim, omega, lim.swing_s, score);
  if (hull.n == 0) return std::numeric_limits<double>::infinity();
  double extent = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < hull.n; ++i) extent = std::max(extent, dot2(hull.p[i] - mid, u));
  return score - extent;
}

struct StepChoice {
  int swing = -1, stance = -1;
  Vector2d target_xy, xi_at_touchdown;  // [m] world x-y
};

// wbmc.stepping.steps.choose_step. swing: -1 to choose; start_xy: nullptr for where it stands.
inline StepChoice choose_step(const Vector2d & xi, double omega, const Soles & s,
                              const StepLimits & lim, double remaining_s, int swing,
                              const Vector2d * start_xy) {
  StepChoice out;
  const double t_left = std::isnan(remaining_s) ? lim.swing_s : std::max(0.0, remaining_s);
  const int foot = swing >= 0 ? swing : best_swing(xi, s, lim, omega, t_left);
  const int stance = 1 - foot;
  const Vector2d cop = nearest_in_rectangle(xi, s.sole[stance].corners);
  const Vector2d xi_td = cop + (xi - cop) * std::exp(omega * t_left);
  const Vector2d direction = xi_td - cop;
  const double norm = norm2(direction);
  const Vector2d u = norm > 1e-9 ? Vector2d(direction / norm) : Vector2d::Zero();
  Vector2d target = xi_td + lim.step_margin * u;
  const Vector2d start = start_xy == nullptr ? s.sole[foot].centre : *start_xy;
  const Vector2d move = target - start;
  const double dist = norm2(move);
  if (dist > lim.max_step) target = start + move * (lim.max_step / dist);
  const Vector2d & c_st = s.sole[stance].centre;
  const Vector2d fwd = forward(s.sole[stance].corners);
  const Vector2d lat = Vector2d(-fwd(1), fwd(0)) * s.side[foot];
  const Vector2d rel = target - c_st;
  const double width = std::min(std::max(dot2(rel, lat), lim.min_width), lim.max_width);
  target = c_st + dot2(rel, fwd) * fwd + width * lat;
  out.swing = foot;
  out.stance = stance;
  out.target_xy = target;
  out.xi_at_touchdown = xi_td;
  return out;
}

// wbmc.stepping.swing.swing_reference: the swing's position [m] and velocity [m/s] at phase s.
inline void swing_reference(const Vector3d & x0, const Vector3d & x1, double s, double duration,
                            double clearance, double apex, Vector3d & x, Vector3d & xd) {
  if (s >= 1.0) {
    x = x1;
    xd.setZero();
    return;
  }
  s = std::max(0.0, s);
  const double b = std::pow(s, 3.0) * (10.0 - 15.0 * s + 6.0 * s * s);
  const double bd = 30.0 * s * s * std::pow(1.0 - s, 2.0) / duration;
  x = x0 + (x1 - x0) * b;
  xd = (x1 - x0) * bd;
  const double w = s < apex ? apex : 1.0 - apex;
  const double r = (s - apex) / w;
  x(2) = x0(2) + (x1(2) - x0(2)) * s + clearance * (1.0 - r * r);
  xd(2) = ((x1(2) - x0(2)) - 2.0 * clearance * r / w) / duration;
}

// The rotation of a flat sole heading yaw [rad] (wbmc.stepping.swing.flat).
inline Matrix3d flat(double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Matrix3d r;
  r << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return r;
}

}  // namespace stepping
}  // namespace wbmc
