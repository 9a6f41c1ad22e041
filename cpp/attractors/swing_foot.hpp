// SwingFoot: stepping when the capture point xi = c + cd/omega leaves the feet-in-place region
// (the support polygon shrunk by region_margin): a sole released and carried to a footstep by
// an end effector (Eq. 16, position and orientation), the stance ankle's torques kept within
// what its sole can push (limit_total). C++ twin of wbmc/attractors/swing_foot.py (the
// readable reference; the geometry in ../stepping.hpp), the same state machine:
// idle -> (xi out, cooldown over) swing -> (landed or timed out) idle.
#pragma once

#include <cmath>
#include <limits>
#include <string>

#include <pinocchio/spatial.hpp>

#include "../stepping.hpp"
#include "attractor.hpp"

namespace wbmc {

struct SwingFoot : Attractor {
  static constexpr double kHullPeriodS = 0.01;  // [s] wbmc.attractors.swing_foot.HULL_PERIOD_S
  static constexpr int kParams = 24;            // the scalars before the soles
  double region_margin = kUnset, front_margin = kUnset;  // [m]
  stepping::StepLimits limits{kUnset, kUnset, kUnset, kUnset, kUnset};
  double clearance = kUnset, apex = kUnset, press = kUnset;  // [m], fraction, [m]
  double k_spring = kUnset, k_damper = kUnset;               // [N/m], [N s/m]
  double k_rot = kUnset, k_rot_damper = kUnset;              // [N m/rad], [N m s/rad]
  double max_force = kUnset;                                 // [N]
  double replan = kUnset, land_height = kUnset, land_tilt = kUnset;  // -, [m], [deg]
  double land_after = kUnset, land_timeout = kUnset, cooldown = kUnset;  // -, [s], [s]
  double cop_margin = kUnset, total_mass = kUnset;                       // -, [kg]
  double min_gain = kUnset;  // [m] a step catches at least this much more than the feet in place
  // the soles, sorted by name: site index, the box bottom's 4 corners in the site's frame
  // (x-y) [m], the ankle joints (indices into the actuated joints), deepest first
  int n_soles = 0;
  std::array<int, 2> site{-1, -1};
  std::array<std::array<stepping::Vector2d, 4>, 2> rect;
  std::array<std::vector<int>, 2> ankles;

  // memory between ticks (wbmc's SwingFoot.memory)
  struct Memory {
    bool swing = false;  // phase: swing, else idle
    int steps = 0;
    double t_land = -std::numeric_limits<double>::infinity();  // [s]
    int foot = -1, stance = -1;                                 // sole 0/1 while swinging
    double t0 = 0.0, yaw = 0.0;                                 // [s], [rad]
    Vector3d x0 = Vector3d::Zero(), target = Vector3d::Zero();  // [m] world
    stepping::Vector2d xi_td = stepping::Vector2d::Zero(), start_xy = stepping::Vector2d::Zero(),
                       footstep = stepping::Vector2d::Zero();  // [m] world x-y
    bool has_xi = false;
    stepping::Vector2d xi = stepping::Vector2d::Zero();  // [m] the last tick's capture point
    double hull_t = -std::numeric_limits<double>::infinity();  // [s]
    unsigned long long hull_key = 0;                             // the supports' bits then
    stepping::Polygon hull;
    stepping::Vector2d heading = stepping::Vector2d::Zero();  // the feet's, with the hull
  } mem;
  stepping::HalfPlanes planes;  // of mem.hull (none below 3 vertices)
  stepping::Soles soles;        // this tick's, when computed
  Eigen::Matrix<double, 6, 1> wrench, vel;
  VectorXd f_swing;

  // params: [region_margin, step_margin, max_step, min_width, max_width, swing_s, clearance,
  //   apex, press, k_spring, k_damper, k_rot, k_rot_damper, max_force, replan, land_height,
  //   land_tilt, land_after, land_timeout, cooldown, cop_margin, total_mass, min_gain,
  //   front_margin, then per sole (sorted by name): site, corners (8, x y each), k, ankle
  //   joints (k)]
  void set(const VectorXd & p, const RobotState & s) override {
    if (p.size() < kParams) expect_size(p, kParams, "swing_foot");
    Eigen::Index i = kParams;
    int count = 0;
    std::array<int, 2> new_site{-1, -1};
    std::array<std::array<stepping::Vector2d, 4>, 2> new_rect;
    std::array<std::vector<int>, 2> new_ankles;
    while (i < p.size()) {
      if (count == 2 || i + 9 >= p.size())
        throw std::invalid_argument("swing_foot: at most two soles of [site, 8 corners, k, k joints]");
      new_site[count] = site_of(p(i), s, "swing_foot");
      for (int c = 0; c < 4; ++c) new_rect[count][c] = stepping::Vector2d(p(i + 1 + 2 * c), p(i + 2 + 2 * c));
      const double k = p(i + 9);
      if (!(k >= 0 && k == (double)(int)k) || i + 10 + (Eigen::Index)k > p.size())
        throw std::invalid_argument("swing_foot: a sole's ankle joint count is out of range");
      for (int j = 0; j < (int)k; ++j) {
        const double joint = p(i + 10 + j);
        if (!(joint >= 0 && joint < (double)s.n && joint == (double)(int)joint))
          throw std::invalid_argument("swing_foot: an ankle joint index is out of range");
        new_ankles[count].push_back((int)joint);
      }
      i += 10 + (Eigen::Index)k;
      ++count;
    }
    region_margin = p(0);
    limits = {p(1), p(2), p(3), p(4), p(5)};
    clearance = p(6);
    apex = p(7);
    press = p(8);
    k_spring = p(9);
    k_damper = p(10);
    k_rot = p(11);
    k_rot_damper = p(12);
    max_force = p(13);
    replan = p(14);
    land_height = p(15);
    land_tilt = p(16);
    land_after = p(17);
    land_timeout = p(18);
    cooldown = p(19);
    cop_margin = p(20);
    total_mass = p(21);
    min_gain = p(22);
    front_margin = p(23);
    if (count != n_soles || new_site != site) reset();  // other soles: the memory is not theirs
    n_soles = count;
    site = new_site;
    rect = new_rect;
    ankles = new_ankles;
  }

  void reset() override {
    mem = Memory();
    planes.n = 0;
  }

  // --- memory: [swing (0/1), steps, t_land, foot, stance, t0, yaw, x0 (3), target (3),
  //   xi_td (2), start_xy (2), footstep (2), has_xi, xi (2), hull_t, hull_key low 32 bits,
  //   high 32 bits, hull count, hull (8 x 2), heading (2), one spare]
  static constexpr Eigen::Index kMemory = 29 + 2 * stepping::kMaxPoints;
  static constexpr Eigen::Index kHeading = 26 + 2 * stepping::kMaxPoints;  // after the hull

  VectorXd memory() const override {
    VectorXd m = VectorXd::Zero(kMemory);
    m(0) = mem.swing ? 1.0 : 0.0;
    m(1) = mem.steps;
    m(2) = mem.t_land;
    m(3) = mem.foot;
    m(4) = mem.stance;
    m(5) = mem.t0;
    m(6) = mem.yaw;
    m.segment<3>(7) = mem.x0;
    m.segment<3>(10) = mem.target;
    m.segment<2>(13) = mem.xi_td;
    m.segment<2>(15) = mem.start_xy;
    m.segment<2>(17) = mem.footstep;
    m(19) = mem.has_xi ? 1.0 : 0.0;
    m.segment<2>(20) = mem.xi;
    m(22) = mem.hull_t;
    m(23) = (double)(mem.hull_key & 0xffffffffULL);
    m(24) = (double)(mem.hull_key >> 32);
    m(25) = mem.hull.n;
    for (int k = 0; k < mem.hull.n; ++k) m.segment<2>(26 + 2 * k) = mem.hull.p[k];
    m.segment<2>(kHeading) = mem.heading;
    return m;
  }

  void set_memory(const Eigen::Ref<const VectorXd> & m) override {
    if (m.size() != kMemory)
      throw std::invalid_argument("swing_foot.memory: expected " + std::to_string(kMemory) +
                                  " values, got " + std::to_string(m.size()));
    const auto flag = [](double x) { return x == 0.0 || x == 1.0; };
    const auto foot = [](double x) { return x == -1.0 || x == 0.0 || x == 1.0; };
    if (!flag(m(0)) || !flag(m(19)) || !foot(m(3)) || !foot(m(4)) ||
        !(m(25) >= 0 && m(25) <= stepping::kMaxPoints && m(25) == (double)(int)m(25)) ||
        (m(0) == 1.0 && (m(3) < 0 || m(4) < 0)))
      throw std::invalid_argument("swing_foot.memory: a flag, foot or hull count out of range");
    Memory out;
    out.swing = m(0) == 1.0;
    out.steps = (int)m(1);
    out.t_land = m(2);
    out.foot = (int)m(3);
    out.stance = (int)m(4);
    out.t0 = m(5);
    out.yaw = m(6);
    out.x0 = m.segment<3>(7);
    out.target = m.segment<3>(10);
    out.xi_td = m.segment<2>(13);
    out.start_xy = m.segment<2>(15);
    out.footstep = m.segment<2>(17);
    out.has_xi = m(19) == 1.0;
    out.xi = m.segment<2>(20);
    out.hull_t = m(22);
    out.hull_key = (unsigned long long)m(23) | ((unsigned long long)m(24) << 32);
    out.hull.n = (int)m(25);
    for (int k = 0; k < out.hull.n; ++k) out.hull.p[k] = m.segment<2>(26 + 2 * k);
    out.heading = m.segment<2>(kHeading);
    mem = out;
    update_planes();
  }

  // The swing sole's site while a foot swings, else -1 (released from the supports).
  int released_site() const override { return mem.swing ? site[mem.foot] : -1; }

  // --- the tick --------------------------------------------------------------------------
  void update_planes() {
    if (mem.hull.n >= 3)
      stepping::halfplanes(mem.hull, planes);
    else
      planes.n = 0;
  }

  // Each sole's centre and corners on the floor (wbmc.stepping.swing.soles_on_floor), this tick's
  // frame placements.
  void soles_on_floor(const RobotState & s) {
    for (int k = 0; k < 2; ++k) {
      const pinocchio::SE3 & placement = s.frame_placement(site[k]);
      const Matrix3d & r = placement.rotation();
      stepping::SoleOnFloor & out = soles.sole[k];
      for (int c = 0; c < 4; ++c) {
        const stepping::Vector2d & q = rect[k][c];
        out.corners[c] = stepping::Vector2d(placement.translation()(0) + (q(0) * r(0, 0) + q(1) * r(0, 1)),
                                            placement.translation()(1) + (q(0) * r(1, 0) + q(1) * r(1, 1)));
      }
      out.centre = (((out.corners[0] + out.corners[1]) + out.corners[2]) + out.corners[3]) / 4.0;
    }
    stepping::sole_sides(soles);
  }

  // The way the feet point (x-y, unit; zero if opposite): the soles' x axes summed
  // (wbmc.stepping.swing.feet_heading).
  stepping::Vector2d heading(const RobotState & s) const {
    stepping::Vector2d total = stepping::Vector2d::Zero();
    for (int k = 0; k < 2; ++k) {
      const Matrix3d & r = s.frame_placement(site[k]).rotation();
      total = total + stepping::Vector2d(r(0, 0), r(1, 0));
    }
    const double norm = std::sqrt(total(0) * total(0) + total(1) * total(1));
    return norm > 1e-9 ? stepping::Vector2d(total / norm) : stepping::Vector2d::Zero();
  }

  // Where the site goes for the sole's centre to land on centre_xy (z: -press).
  Vector3d site_target(int k, const stepping::Vector2d & centre_xy, double yaw) const {
    const stepping::Vector2d mean = (((rect[k][0] + rect[k][1]) + rect[k][2]) + rect[k][3]) / 4.0;
    const double c = std::cos(yaw), sn = std::sin(yaw);
    const stepping::Vector2d offset(c * mean(0) + (-sn) * mean(1), sn * mean(0) + c * mean(1));
    return Vector3d(centre_xy(0) - offset(0), centre_xy(1) - offset(1), -press);
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    tau.setZero();
    if (n_soles != 2) return;
    const double t = s.time;
    const Vector3d cd = s.hg.head<3>() / total_mass;
    const double omega = stepping::omega_of(s.com_world(2));
    mem.xi = s.com_world.head<2>() + cd.head<2>() / omega;
    mem.has_xi = true;
    const stepping::Vector2d xi = mem.xi;
    const bool idle = !mem.swing;
    const bool fresh = t - mem.hull_t < kHullPeriodS - 1e-9;
    bool have_soles = false;
    if (!(idle && fresh && mem.hull_key == s.contact_mask)) {
      soles_on_floor(s);
      have_soles = true;
      std::array<stepping::Vector2d, stepping::kMaxPoints> on_floor;
      int k = 0;
      for (int j = 0; j < 2; ++j)
        if (s.in_contact(site[j]))
          for (const stepping::Vector2d & c : soles.sole[j].corners) on_floor[k++] = c;
      stepping::convex_hull(on_floor.data(), k, mem.hull);
      update_planes();
      mem.hull_t = t;
      mem.hull_key = s.contact_mask;
      mem.heading = heading(s);
    }
    if (idle) {
      if (planes.n == 0 ||
          stepping::region_distance(planes, xi, region_margin, mem.heading, front_margin) >= 0.0)
        return;  // the feet in place recover it
      if (t - mem.t_land < cooldown) return;
      if (!have_soles) soles_on_floor(s);
      const double omega = stepping::omega_of(s.com_world(2));
      if (stepping::step_gain(xi, soles, limits, omega, mem.hull) < min_gain) return;  // feet in place
      start_step(s, xi, t);
      return;  // released from the next tick
    }
    if (!have_soles) soles_on_floor(s);
    swing(s, xi, t, tau);
  }

  void start_step(RobotState & s, const stepping::Vector2d & xi, double t) {
    const double omega = stepping::omega_of(s.com_world(2));
    const stepping::StepChoice choice =
        stepping::choose_step(xi, omega, soles, limits, kUnset, -1, nullptr);
    const pinocchio::SE3 & placement = s.frame_placement(site[choice.swing]);
    const double yaw = std::atan2(placement.rotation()(1, 0), placement.rotation()(0, 0));
    mem.swing = true;
    mem.foot = choice.swing;
    mem.stance = choice.stance;
    mem.t0 = t;
    mem.x0 = placement.translation();
    mem.yaw = yaw;
    mem.xi_td = choice.xi_at_touchdown;
    mem.start_xy = soles.sole[choice.swing].centre;
    mem.footstep = choice.target_xy;
    mem.target = site_target(choice.swing, choice.target_xy, yaw);
  }

  void swing(RobotState & s, const stepping::Vector2d & xi, double t, Eigen::Ref<VectorXd> tau) {
    const int foot = mem.foot;
    const int sw = site[foot];
    const double elapsed = t - mem.t0;
    const double phase = elapsed / limits.swing_s;
    if (phase < replan) {  // the footstep follows the capture point for a while
      const double omega = stepping::omega_of(s.com_world(2));
      const stepping::StepChoice choice = stepping::choose_step(
          xi, omega, soles, limits, limits.swing_s - elapsed, foot, &mem.start_xy);
      mem.target = site_target(foot, choice.target_xy, mem.yaw);
      mem.footstep = choice.target_xy;
      mem.xi_td = choice.xi_at_touchdown;
    }
    const pinocchio::SE3 & placement = s.frame_placement(sw);
    const double height = placement.translation()(2);
    const double tilt =
        std::acos(std::max(-1.0, std::min(1.0, placement.rotation()(2, 2)))) * (180.0 / M_PI);
    const bool landed = phase >= land_after && height <= land_height && tilt <= land_tilt;
    if (landed || elapsed >= limits.swing_s + land_timeout) {
      mem.swing = false;
      mem.t_land = t;
      mem.steps += 1;
      return;
    }
    if (s.in_contact(sw)) return;  // still a support this tick: the sole is held
    Vector3d x_ref, xd_ref;
    stepping::swing_reference(mem.x0, mem.target, phase, limits.swing_s, clearance, apex, x_ref,
                              xd_ref);
    const Matrix6x & jac = s.frame_jacobian(sw);
    vel.noalias() = jac * s.v;
    Vector3d force = k_spring * (x_ref - placement.translation()) +
                     k_damper * (xd_ref - vel.head<3>());
    const Matrix3d r_err = stepping::flat(mem.yaw) * placement.rotation().transpose();
    Vector3d moment = k_rot * pinocchio::log3(r_err) - k_rot_damper * vel.tail<3>();
    const double norm = force.norm();
    if (max_force > 0 && norm > max_force) {
      const double scale = max_force / norm;
      force = force * scale;
      moment = moment * scale;
    }
    wrench.head<3>() = force;
    wrench.tail<3>() = moment;
    f_swing.noalias() = jac.transpose() * wrench;
    s.project(f_swing, tau);
  }

  // While a foot swings, the stance sole's ankle torques clipped to cop_margin of what the
  // sole can push with the robot's weight on it (wbmc/sole_cop.py: clip_to_sole).
  bool limit_total(RobotState & s, Eigen::Ref<VectorXd> total) override {
    if (!mem.swing) return false;
    const int st = site[mem.stance];
    if (!s.in_contact(st)) return false;
    const double normal_n = 1.0 * total_mass * stepping::kG;
    const Matrix6x & jac = s.frame_jacobian(st);
    const Matrix3d & rot = s.frame_placement(st).rotation();
    for (int j : ankles[mem.stance]) {
      const Eigen::Index col = 6 + j;
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const stepping::Vector2d & corner : rect[mem.stance]) {
        const Vector3d r = rot * Vector3d(corner(0), corner(1), 0.0);
        const double lin_z = jac(2, col) + (jac(3, col) * r(1) - jac(4, col) * r(0));
        const double value = -normal_n * lin_z;
        lo = std::min(lo, value);
        hi = std::max(hi, value);
      }
      const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo) * cop_margin;
      total(j) = std::min(std::max(total(j), mid - half), mid + half);
    }
    return true;
  }
};

}  // namespace wbmc
