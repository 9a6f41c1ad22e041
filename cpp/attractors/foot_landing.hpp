// FootLanding: a lifted foot is attracted back to where it last stood (EEff on the feet; a
// point foot: the position spring alone; a touching foot faster than slide_speed pulled back
// too; a full sole support farther than creep_tolerance from where it landed pulled back on
// the excess; a lifted one's target `press` below its touchdown pose, so it comes down onto
// the floor);
// wbmc/attractors/foot_landing.py.
#pragma once

#include <algorithm>
#include <vector>

#include <pinocchio/spatial.hpp>

#include "attractor.hpp"

namespace wbmc {

struct FootLanding : Attractor {
  double k_spring = kUnset, k_damper = kUnset;  // [N/m], [N s/m]
  double k_rot = kUnset, k_rot_damper = kUnset;  // [N m/rad], [N m s/rad]
  double max_force = kUnset;                     // [N]
  double slide_speed = kUnset;                   // [m/s] a touching foot faster is sliding
  double creep_tolerance = kUnset;               // [m] a support farther from x_land creeps
  double press = kUnset;                         // [m] a lifted foot's target below x_td
  std::vector<int> soles;                        // the feet's site indices (soles, point feet)
  struct Touchdown {
    bool known = false;
    Vector3d position;
    Matrix3d rotation;
  };
  std::vector<Touchdown> touchdown;  // per sole: its last pose in contact (world)
  struct Landed {
    bool known = false;
    Vector3d position;
  };
  std::vector<Landed> landed;  // per sole: where it landed as a support (world)
  Eigen::Matrix<double, 6, 1> wrench, vel;
  VectorXd f_sole, tau_sole;

  // params: [k_spring, k_damper, k_rot, k_rot_damper, max_force, slide_speed,
  // creep_tolerance, press, feet...]
  void set(const VectorXd & p, const RobotState & s) override {
    if (p.size() < 8) expect_size(p, 8, "foot_land");
    std::vector<int> new_soles;
    for (Eigen::Index i = 8; i < p.size(); ++i) new_soles.push_back(site_of(p(i), s, "foot_land"));
    k_spring = p(0);
    k_damper = p(1);
    k_rot = p(2);
    k_rot_damper = p(3);
    max_force = p(4);
    slide_speed = p(5);
    creep_tolerance = p(6);
    press = p(7);
    if (new_soles != soles) {
      soles = new_soles;
      touchdown.assign(soles.size(), Touchdown());
      landed.assign(soles.size(), Landed());
    }
  }

  void reset() override {
    touchdown.assign(soles.size(), Touchdown());
    landed.assign(soles.size(), Landed());
  }

  // Per sole: [known (0/1), position (3) [m], rotation (9, row-major), landed (0/1), where it
  // landed (3) [m]], zeros when unknown.
  static constexpr Eigen::Index kPerSole = 17;

  VectorXd memory() const override {
    VectorXd m = VectorXd::Zero(kPerSole * (Eigen::Index)touchdown.size());
    for (size_t i = 0; i < touchdown.size(); ++i) {
      const Touchdown & t = touchdown[i];
      if (!t.known) continue;
      double * row = m.data() + kPerSole * (Eigen::Index)i;
      row[0] = 1.0;
      for (int a = 0; a < 3; ++a) row[1 + a] = t.position(a);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) row[4 + 3 * a + b] = t.rotation(a, b);
    }
    for (size_t i = 0; i < landed.size(); ++i) {
      if (!landed[i].known) continue;
      double * row = m.data() + kPerSole * (Eigen::Index)i;
      row[13] = 1.0;
      for (int a = 0; a < 3; ++a) row[14 + a] = landed[i].position(a);
    }
    return m;
  }

  void set_memory(const Eigen::Ref<const VectorXd> & m) override {
    const Eigen::Index expected = kPerSole * (Eigen::Index)soles.size();
    if (m.size() != expected)
      throw std::invalid_argument(
          "foot_land.memory: expected " + std::to_string(expected) + " values (" +
          std::to_string(soles.size()) +
          " soles x [known, position 3, rotation 9, landed, position 3]), got " +
          std::to_string(m.size()));
    for (Eigen::Index i = 0; i < (Eigen::Index)soles.size(); ++i)
      for (const Eigen::Index flag : {Eigen::Index(0), Eigen::Index(13)})
        if (m(kPerSole * i + flag) != 0.0 && m(kPerSole * i + flag) != 1.0)
          throw std::invalid_argument("foot_land.memory: sole " + std::to_string(i) + "'s " +
                                      (flag ? "landed" : "known") + " flag must be 0 or 1, got " +
                                      std::to_string(m(kPerSole * i + flag)));
    for (size_t i = 0; i < soles.size(); ++i) {
      const double * row = m.data() + kPerSole * (Eigen::Index)i;
      Touchdown & t = touchdown[i];
      t.known = row[0] == 1.0;
      for (int a = 0; a < 3; ++a) t.position(a) = row[1 + a];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) t.rotation(a, b) = row[4 + 3 * a + b];
      landed[i].known = row[13] == 1.0;
      for (int a = 0; a < 3; ++a) landed[i].position(a) = row[14 + a];
    }
  }

  // The pull [N] (world) on a touching foot at `position` back toward where it landed, past
  // creep_tolerance; false within it, off, or unless `holds` (a sole that is a support; one
  // released for a step forgets where it landed).
  bool creep_force(size_t i, const Vector3d & position, bool holds, Vector3d & force) {
    if (!(creep_tolerance > 0.0) || !holds) {
      landed[i].known = false;
      return false;
    }
    if (!landed[i].known) {
      landed[i].known = true;
      landed[i].position = position;
    }
    const Vector3d d = position - landed[i].position;
    const double dist = d.norm();
    const double excess = dist - creep_tolerance;
    if (!(excess > 0.0)) return false;
    force = (-k_spring * excess / dist) * d;
    const double norm = force.norm();
    if (max_force > 0 && norm > max_force) force *= max_force / norm;
    return true;
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    tau.setZero();
    for (size_t i = 0; i < soles.size(); ++i) {
      const int site = soles[i];
      const pinocchio::SE3 & placement = s.frame_placement(site);
      const bool point = s.rows(site) == 3;
      const bool support = s.in_contact(site);
      if (s.touching(site)) {
        bool sliding = false;
        if (slide_speed > 0 && touchdown[i].known && support) {  // (a support)
          vel.noalias() = s.frame_jacobian(site) * s.v;
          sliding = vel.head<3>().norm() > slide_speed;
        }
        if (!sliding) {
          touchdown[i].known = true;
          touchdown[i].position = placement.translation();
          touchdown[i].rotation = placement.rotation();
          Vector3d creep;
          // (a full sole: the compiled tick has no line soles, they run in Python)
          if (creep_force(i, placement.translation(), support && !point, creep)) {
            f_sole.noalias() = s.frame_jacobian(site).topRows<3>().transpose() * creep;
            tau += f_sole.tail(s.n);
          }
          continue;
        }
      } else {
        landed[i].known = false;
      }
      if (!touchdown[i].known) continue;
      const Matrix6x & jac = s.frame_jacobian(site);
      vel.noalias() = jac * s.v;
      Vector3d target = touchdown[i].position;
      target.z() -= press;
      Vector3d force = k_spring * (target - placement.translation()) - k_damper * vel.head<3>();
      Vector3d moment = Vector3d::Zero();  // a point foot: no orientation to hold
      if (!point) {
        const Matrix3d r_err = touchdown[i].rotation * placement.rotation().transpose();
        moment = k_rot * pinocchio::log3(r_err) - k_rot_damper * vel.tail<3>();
      }
      const double norm = force.norm();
      if (max_force > 0 && norm > max_force) {
        const double scale = max_force / norm;
        force *= scale;
        moment *= scale;
      }
      wrench.head<3>() = force;
      wrench.tail<3>() = moment;
      f_sole.noalias() = jac.transpose() * wrench;
      if (s.in_contact(site)) {
        tau += f_sole.tail(s.n);  // still a support: the swing leg's own joints
      } else {
        s.project(f_sole, tau_sole);
        tau += tau_sole;
      }
    }
  }
};

}  // namespace wbmc
