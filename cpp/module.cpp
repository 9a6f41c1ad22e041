// nanobind module `_wbmc_tick`: the compiled tick behind wbmc.compiled.CompiledTick.
// Pinocchio is used header-only; the model arrives as arrays from the Python pinocchio model.
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/multibody/joint.hpp>

#include <chrono>
#include <cmath>
#include <map>

#include "controller.hpp"
#ifdef WBMC_LOOP_STEP
#include "loop_step.hpp"  // the loop step with MuJoCo (built when its headers were found)
#endif

namespace nb = nanobind;
using namespace wbmc;

using CArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using OutMatrix = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using OutBool = nb::ndarray<bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using InBool = nb::ndarray<const bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using OutVector = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using InInts = nb::ndarray<const int, nb::ndim<1>, nb::device::cpu>;  // (any stride)

namespace {

pinocchio::SE3 se3_of(const double * h) {  // row-major 4x4 homogeneous
  Matrix3d r;
  Vector3d p;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = h[4 * i + j];
    p(i) = h[4 * i + 3];
  }
  return pinocchio::SE3(r, p);
}

void check(bool ok, const std::string & what) {
  if (!ok) throw std::invalid_argument(what);
}

// The model: joints 1..nj-1 (type, parent, placement, axis, inertia), armature, sites.
Model build_model(const std::vector<std::string> & types, const std::vector<int> & parents,
                  CArray placements, CArray axes, CArray masses, CArray levers, CArray inertias,
                  CArray armature, const std::vector<int> & site_parents, CArray site_placements,
                  std::vector<pinocchio::FrameIndex> & site_frames) {
  const size_t nj = types.size();
  check(parents.size() == nj && placements.size() == 16 * nj && axes.size() == 3 * nj &&
            masses.size() == nj && levers.size() == 3 * nj && inertias.size() == 9 * nj,
        "model arrays: one entry per joint expected");
  Model m;
  for (size_t j = 0; j < nj; ++j) {
    const pinocchio::SE3 placement = se3_of(placements.data() + 16 * j);
    const std::string name = "j" + std::to_string(j + 1);
    const std::string & t = types[j];
    const Vector3d axis(axes.data()[3 * j], axes.data()[3 * j + 1], axes.data()[3 * j + 2]);
    pinocchio::JointIndex id;
    check(parents[j] >= 0 && parents[j] <= (int)j, "model arrays: parent after child");
    if (t == "JointModelFreeFlyer") id = m.addJoint(parents[j], pinocchio::JointModelFreeFlyer(), placement, name);
    else if (t == "JointModelRX") id = m.addJoint(parents[j], pinocchio::JointModelRX(), placement, name);
    else if (t == "JointModelRY") id = m.addJoint(parents[j], pinocchio::JointModelRY(), placement, name);
    else if (t == "JointModelRZ") id = m.addJoint(parents[j], pinocchio::JointModelRZ(), placement, name);
    else if (t == "JointModelRevoluteUnaligned")
      id = m.addJoint(parents[j], pinocchio::JointModelRevoluteUnaligned(axis), placement, name);
    else throw std::invalid_argument("joint type " + t + " has no compiled counterpart");
    Matrix3d inertia;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) inertia(a, b) = inertias.data()[9 * j + 3 * a + b];
    const Vector3d lever(levers.data()[3 * j], levers.data()[3 * j + 1], levers.data()[3 * j + 2]);
    m.appendBodyToJoint(id, pinocchio::Inertia(masses.data()[j], lever, pinocchio::Symmetric3(inertia)),
                        pinocchio::SE3::Identity());
  }
  check(armature.size() == (size_t)m.nv, "armature: expected nv values");
  for (int i = 0; i < m.nv; ++i) m.armature(i) = armature.data()[i];
  check(site_placements.size() == 16 * site_parents.size(), "site arrays: one per site");
  for (size_t s = 0; s < site_parents.size(); ++s) {
    site_frames.push_back(m.addFrame(pinocchio::Frame("site" + std::to_string(s),
                                                      site_parents[s], 0,
                                                      se3_of(site_placements.data() + 16 * s),
                                                      pinocchio::OP_FRAME),
                                     false));
  }
  return m;
}

struct PyController {
  std::unique_ptr<Controller> c;

  PyController(const std::vector<std::string> & types, const std::vector<int> & parents,
               CArray placements, CArray axes, CArray masses, CArray levers, CArray inertias,
               CArray armature, const std::vector<int> & site_parents, CArray site_placements,
               const VectorXd & tau_limit) {
    std::vector<pinocchio::FrameIndex> frames;
    Model m = build_model(types, parents, placements, axes, masses, levers, inertias, armature,
                          site_parents, site_placements, frames);
    c = std::make_unique<Controller>(std::move(m), std::move(frames), tau_limit);
  }

  // MuJoCo -> pinocchio coordinates (wbmc.model.Coman.q_from_mj / v_from_mj): quaternion
  // wxyz -> xyzw, base linear velocity world -> base frame, joints by index.
  std::vector<int> mj_qpos_idx, mj_dof_idx;
  size_t mj_nq = 0, mj_nv = 0;
  VectorXd q_buf, v_buf;

  void set_mujoco_map(const std::vector<int> & qpos_idx, const std::vector<int> & dof_idx,
                      size_t nq, size_t nv) {
    check(qpos_idx.size() == (size_t)c->state.n && dof_idx.size() == (size_t)c->state.n,
          "mujoco map: one index per joint expected");
    for (size_t i = 0; i < qpos_idx.size(); ++i)
      check(qpos_idx[i] >= 7 && (size_t)qpos_idx[i] < nq && dof_idx[i] >= 6 &&
                (size_t)dof_idx[i] < nv,
            "mujoco map: index out of range");
    mj_qpos_idx = qpos_idx;
    mj_dof_idx = dof_idx;
    mj_nq = nq;
    mj_nv = nv;
  }

  void from_mujoco(const double * qpos, const double * qvel) {
    const Eigen::Index n = c->state.n;
    q_buf.resize(c->model.nq);
    v_buf.resize(c->model.nv);
    q_buf.head<3>() = Eigen::Map<const Vector3d>(qpos);
    q_buf.segment<3>(3) = Eigen::Map<const Vector3d>(qpos + 4);
    q_buf(6) = qpos[3];
    const double w = qpos[3], x = qpos[4], y = qpos[5], z = qpos[6];
    const double sc = 2.0 / (w * w + x * x + y * y + z * z);
    Matrix3d r;
    r << 1 - sc * (y * y + z * z), sc * (x * y - w * z), sc * (x * z + w * y),
        sc * (x * y + w * z), 1 - sc * (x * x + z * z), sc * (y * z - w * x),
        sc * (x * z - w * y), sc * (y * z + w * x), 1 - sc * (x * x + y * y);
    v_buf.head<3>().noalias() = r.transpose() * Eigen::Map<const Vector3d>(qvel);
    v_buf.segment<3>(3) = Eigen::Map<const Vector3d>(qvel + 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      q_buf(7 + i) = qpos[mj_qpos_idx[i]];
      v_buf(6 + i) = qvel[mj_dof_idx[i]];
    }
  }

  // One tick. x, xd: pinocchio (q, v) or, with from_mujoco, MuJoCo (qpos, qvel).
  // out: (3 + attractors) x n rows [gc, total, cmd, weighted torque per slot]; state_out:
  // [q (nq), v (nv), hg (6), com (3), M (nv x nv, row-major)]. Returns tau_total's finiteness.
  bool run(CArray x, CArray xd, bool mujoco, unsigned long long contacts,
           unsigned long long touching, InBool locked, bool active, OutMatrix out,
           OutBool saturated, OutVector state_out) {
    const size_t nq = c->model.nq, nv = c->model.nv;
    if (mujoco) {
      check(!mj_qpos_idx.empty(), "run: set_mujoco_map first");
      check(x.size() == mj_nq && xd.size() == mj_nv, "qpos/qvel: MuJoCo sizes expected");
    } else {
      check(x.size() == nq, "q: expected nq values");
      check(xd.size() == nv, "v: expected nv values");
    }
    check(locked.shape(0) == 0 || locked.shape(0) == (size_t)c->state.n, "locked: expected 0 or n");
    return run_on(x.data(), xd.data(), mujoco, contacts, touching,
                  locked.shape(0) ? locked.data() : nullptr, active, out, saturated, state_out);
  }

  // The state arrays bound once (a simulation's MjData qpos and qvel, or a caller's q and v:
  // the very arrays, no copy: noconvert), so that a tick passes no array in (run_bound); the
  // handles keep them alive.
  CArray bound_qpos, bound_qvel;
  bool bound = false, bound_mujoco = false;

  void bind(CArray x, CArray xd, bool mujoco) {
    if (mujoco) {
      check(!mj_qpos_idx.empty(), "bind: set_mujoco_map first");
      check(x.ndim() == 1 && xd.ndim() == 1 && x.size() == mj_nq && xd.size() == mj_nv,
            "bind: MuJoCo's qpos and qvel (nq, nv) expected");
    } else {
      check(x.ndim() == 1 && xd.ndim() == 1 && x.size() == (size_t)c->model.nq &&
                xd.size() == (size_t)c->model.nv,
            "bind: q and v (nq, nv) expected");
    }
    bound_qpos = x;
    bound_qvel = xd;
    bound_mujoco = mujoco;
    bound = true;
  }

  // And the MjData's ctrl, with the actuator of each joint and its ctrl per N m (1 / gear):
  // run_bound(write_ctrl=true) then sets ctrl[act[i]] = tau_cmd[i] * per_nm[i] on a finite tick.
  OutVector bound_ctrl;
  std::vector<int> ctrl_act;
  std::vector<double> ctrl_per_nm;

  void bind_ctrl(OutVector ctrl, const std::vector<int> & act, const std::vector<double> & per_nm) {
    check(act.size() == (size_t)c->state.n && per_nm.size() == act.size(),
          "bind_ctrl: one actuator and one ctrl per N m per joint expected");
    for (int a : act) check(a >= 0 && (size_t)a < ctrl.shape(0), "bind_ctrl: no such actuator");
    bound_ctrl = ctrl;
    ctrl_act = act;
    ctrl_per_nm = per_nm;
  }

  // run() on the bound arrays' current values, no locked joint; with write_ctrl (and
  // bind_ctrl) a finite tick's tau_cmd goes to the bound ctrl. Returns the finiteness.
  bool run_bound(unsigned long long contacts, unsigned long long touching, bool active,
                 OutMatrix out, OutBool saturated, OutVector state_out, bool write_ctrl) {
    check(bound, "run_bound: bind first");
    check(!write_ctrl || !ctrl_act.empty(), "run_bound: bind_ctrl first");
    const bool finite = run_on(bound_qpos.data(), bound_qvel.data(), bound_mujoco, contacts,
                               touching, nullptr, active, out, saturated, state_out);
    if (finite && write_ctrl) {
      double * ctrl = bound_ctrl.data();
      const double * cmd = out.data() + 2 * out.shape(1);
      for (size_t i = 0; i < ctrl_act.size(); ++i) ctrl[ctrl_act[i]] = cmd[i] * ctrl_per_nm[i];
    }
    return finite;
  }

  bool run_on(const double * x, const double * xd, bool mujoco, unsigned long long contacts,
              unsigned long long touching, const bool * locked, bool active, OutMatrix out,
              OutBool saturated, OutVector state_out) {
    const RobotState & s = c->state;
    const size_t nq = c->model.nq, nv = c->model.nv;
    check(out.shape(0) == 3 + c->attractors.size() && out.shape(1) == (size_t)s.n,
          "out: expected (3 + attractors) x n");
    check(saturated.shape(0) == (size_t)s.n, "saturated: expected n");
    check(state_out.shape(0) == nq + nv + 9 + nv * nv, "state_out: nq + nv + 9 + nv^2");
    c->check_configured();
    Eigen::Map<RowMatrixXd> outm(out.data(), out.shape(0), out.shape(1));
    bool finite;
    {
      nb::gil_scoped_release release;
      if (mujoco) {
        from_mujoco(x, xd);
      } else {
        q_buf = Eigen::Map<const VectorXd>(x, nq);
        v_buf = Eigen::Map<const VectorXd>(xd, nv);
      }
      finite = c->run(q_buf, v_buf, contacts, touching, locked, active, outm, saturated.data());
      double * so = state_out.data();
      Eigen::Map<VectorXd>(so, nq) = q_buf;
      Eigen::Map<VectorXd>(so + nq, nv) = v_buf;
      Eigen::Map<VectorXd>(so + nq + nv, 6) = s.hg;
      Eigen::Map<VectorXd>(so + nq + nv + 6, 3) = s.com_world;
      Eigen::Map<RowMatrixXd>(so + nq + nv + 9, nv, nv) = s.mass_matrix;
    }
    return finite;
  }

  // MinEff's effort gradient (Eq. 5, cpp/effort.hpp) at (q, v) with these supports; w empty =
  // identity (tests: against wbmc.effort.effort_gradient, pinocchio's derivative algorithms).
  VectorXd effort_gradient(CArray q, CArray v, unsigned long long contacts, const VectorXd & w) {
    check(q.shape(0) == (size_t)c->model.nq && v.shape(0) == (size_t)c->model.nv,
          "effort_gradient: expected q (nq) and v (nv)");
    check(w.size() == 0 || w.size() == c->state.n, "effort_gradient: w: expected n or none");
    Eigen::Map<const VectorXd> qm(q.data(), c->model.nq), vm(v.data(), c->model.nv);
    c->state.compute(qm, vm, contacts, contacts, nullptr);
    EffortGradient eg;
    VectorXd grad;
    eg.compute(c->state, w, grad);
    return grad;
  }

  // Median time [us] of each part of the tick over `repeat` runs at one state (bench only).
  std::map<std::string, double> profile(CArray q, CArray v, unsigned long long contacts,
                                        unsigned long long touching, int repeat) {
    Eigen::Map<const VectorXd> qm(q.data(), c->model.nq), vm(v.data(), c->model.nv);
    Controller & ctl = *c;
    ctl.check_configured();
    RobotState & s = ctl.state;
    std::map<std::string, double> out;
    auto median_us = [repeat](auto && fn) {
      std::vector<double> t(repeat);
      for (int i = 0; i < repeat; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        fn();
        t[i] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      }
      std::nth_element(t.begin(), t.begin() + repeat / 2, t.end());
      return t[repeat / 2];
    };
    nb::gil_scoped_release release;
    out["crba_world"] = median_us([&] {
      pinocchio::crba(ctl.model, ctl.data, qm, pinocchio::Convention::WORLD);
      pinocchio::updateFramePlacements(ctl.model, ctl.data);
    });
    out["state"] = median_us([&] { s.compute(qm, vm, contacts, touching, nullptr); });
    out["projection"] = median_us([&] { s.solver.compute(s.jc, s.n); });
    VectorXd tau(s.n), grad;
    for (size_t k = 0; k < ctl.attractors.size(); ++k) {
      Attractor & a = *ctl.attractors[k];
      out["attractor_" + std::to_string(k)] = median_us([&] {
        std::fill(s.frame_jac_ok.begin(), s.frame_jac_ok.end(), 0);
        a.torque(s, tau);
      });
    }
    EffortGradient eg;
    VectorXd no_w;
    out["effort_gradient"] = median_us([&] { eg.compute(s, no_w, grad); });
    RowMatrixXd rows(3 + ctl.attractors.size(), s.n);
    std::vector<char> sat(s.n);
    out["tick"] = median_us([&] {
      ctl.run(qm, vm, contacts, touching, nullptr, true, rows, reinterpret_cast<bool *>(sat.data()));
    });
    return out;
  }
};

// The common case of wbmc.sim.Simulation.check_health in one call on an MjData's bound arrays:
// true when the state is clearly healthy (no reset warning, time not gone back, |qvel|^2 below
// 0.999e6, a finite state, a floating root clearly above the fall height and clearly less
// tilted than the fall tilt), which is exactly when the Python check finds nothing; false
// means "not clearly": the Python check then decides and words the message, as before.
struct HealthCheck {
  CArray qpos, qvel;
  InInts warnings;  // MjData.warning.number (a strided view)
  std::vector<int> reset_warnings;
  bool floating = true;

  HealthCheck(CArray qpos_, CArray qvel_, InInts warnings_, std::vector<int> reset,
              bool floating_)
  : qpos(qpos_), qvel(qvel_), warnings(warnings_), reset_warnings(std::move(reset)),
    floating(floating_) {
    check(qpos.ndim() == 1 && qvel.ndim() == 1, "health: qpos and qvel: vectors expected");
    check(!floating || qpos.shape(0) >= 7, "health: a floating base has 7 root coordinates");
    for (int w : reset_warnings)
      check(w >= 0 && (size_t)w < warnings.shape(0), "health: no such warning index");
  }

  bool clearly_ok(double t, double last_time, double fall_height, double tilt_deg) const {
    const int * counts = warnings.data();
    const int64_t stride = warnings.stride(0);
    for (int w : reset_warnings)
      if (counts[w * stride] > 0) return false;
    if (t < last_time - 1e-12) return false;
    const double * v = qvel.data();
    double vv = 0.0;
    for (size_t i = 0; i < qvel.shape(0); ++i) vv += v[i] * v[i];
    if (!(vv < 0.999e6)) return false;  // (NaN: false)
    const double * q = qpos.data();
    if (!floating) {
      for (size_t i = 0; i < qpos.shape(0); ++i)
        if (!std::isfinite(q[i])) return false;
      return true;
    }
    const double z = q[2], w = q[3], x = q[4], y = q[5], zq = q[6];
    if (!std::isfinite(z + w + x + y + zq)) return false;
    const double up = 1.0 - 2.0 * (x * x + y * y) / (w * w + x * x + y * y + zq * zq);
    const double tilt = std::acos(std::max(-1.0, std::min(1.0, up))) * (180.0 / M_PI);
    return z > fall_height + 1e-9 && tilt < tilt_deg - 1e-9;  // (margins: never a knife edge)
  }
};

// wbmc.contacts.SoleContacts.update for feet with touch sensors, on an MjData's bound
// sensordata and site_xpos: the same comparisons in the same order (IEEE doubles, as Python's
// floats), so the same supports and touches; its memory (last_touch [s], touch_z [m] per foot)
// lives here and Python reads and sets it whole (SoleContacts._last_touch, _touch_z).
struct SoleSensors {
  std::vector<int> sensor_adr, sole_site;
  double min_force, flat_height, persist_s, persist_height;
  std::vector<double> last_touch, touch_z;
  CArray sensordata;
  nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu> site_xpos;
  bool bound = false;

  SoleSensors(std::vector<int> adr, std::vector<int> sites, double min_force_, double flat,
              double persist_s_, double persist_height_)
  : sensor_adr(std::move(adr)), sole_site(std::move(sites)), min_force(min_force_),
    flat_height(flat), persist_s(persist_s_), persist_height(persist_height_) {
    check(sensor_adr.size() == sole_site.size() && sensor_adr.size() <= 32,
          "sole sensors: one sensor address and one site per foot (at most 32)");
    last_touch.assign(sensor_adr.size(), -INFINITY);
    touch_z.assign(sensor_adr.size(), 0.0);
  }

  void bind(CArray sensordata_, nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu> xpos) {
    check(sensordata_.ndim() == 1 && xpos.shape(1) == 3, "sole sensors: sensordata, site_xpos");
    for (size_t i = 0; i < sensor_adr.size(); ++i)
      check(sensor_adr[i] >= 0 && (size_t)sensor_adr[i] < sensordata_.shape(0) &&
                sole_site[i] >= 0 && (size_t)sole_site[i] < xpos.shape(0),
            "sole sensors: a sensor address or site out of range");
    sensordata = sensordata_;
    site_xpos = xpos;
    bound = true;
  }

  // Bits 0..k-1: the supports; bits 32..32+k-1: the feet touching now.
  unsigned long long update(double t) {
    check(bound, "sole sensors: bind first");
    const double * sd = sensordata.data();
    const double * xpos = site_xpos.data();
    unsigned long long support = 0, touch = 0;
    for (size_t i = 0; i < sensor_adr.size(); ++i) {
      const double force = sd[sensor_adr[i]];
      const double z = xpos[3 * sole_site[i] + 2];
      if (t < last_touch[i]) last_touch[i] = -INFINITY;  // time went back: a reset
      if (force > min_force && z < flat_height) touch |= 1ULL << i;
      bool on;
      if (force > min_force) {
        last_touch[i] = t;
        touch_z[i] = z;
        on = true;
      } else {
        on = t - last_touch[i] < persist_s && z - touch_z[i] < persist_height;
      }
      if (on) support |= 1ULL << i;
    }
    return support | (touch << 32);
  }

  void set_memory(std::vector<double> & target, const std::vector<double> & value, const char * what) {
    check(value.size() == sensor_adr.size(), std::string("sole sensors: ") + what + ": one value per foot");
    target = value;
  }
};

}  // namespace

NB_MODULE(_wbmc_tick, m) {
  m.doc() = "The WBMC tick in C++ (wbmc.compiled); the Python tick is its reference.";
  // Objects still referenced at interpreter exit (a simulation kept by a module-level cache,
  // a test's fixture) are not leaks of the bindings: the process ends, the OS frees them.
  nb::set_leak_warnings(false);
  m.def("kinds", &compiled_kinds, "The attractor kinds with a compiled counterpart.");
  nb::class_<PyController>(m, "Controller")
      .def(nb::init<const std::vector<std::string> &, const std::vector<int> &, CArray, CArray,
                    CArray, CArray, CArray, CArray, const std::vector<int> &, CArray,
                    const VectorXd &>())
      .def("add", [](PyController & p, const std::string & kind) { return p.c->add(kind); })
      .def("set", [](PyController & p, int slot, bool enabled, double weight, const VectorXd & params) {
        p.c->set(slot, enabled, weight, params);
      })
      .def("reset", [](PyController & p) { p.c->reset(); })
      .def("memory", [](PyController & p) { return p.c->memory(); },
           "Every slot's memory between ticks (a list of float64 vectors, slot order).")
      .def("memory_flat",
           [](PyController & p) {
             const std::vector<VectorXd> mem = p.c->memory();
             Eigen::Index total = 0;
             for (const VectorXd & m : mem) total += m.size();
             VectorXd flat(total);
             std::vector<Eigen::Index> sizes;
             sizes.reserve(mem.size());
             Eigen::Index at = 0;
             for (const VectorXd & m : mem) {
               flat.segment(at, m.size()) = m;
               at += m.size();
               sizes.push_back(m.size());
             }
             return std::make_pair(flat, sizes);
           },
           "memory() in one array: (every slot's vector concatenated, the sizes).")
      .def("set_memory",
           [](PyController & p, const std::vector<VectorXd> & mem) { p.c->set_memory(mem); },
           "Restores memory(): one vector per slot, each of the size memory() gave.")
      .def("clear", [](PyController & p) { p.c->clear(); })
      .def("set_time", [](PyController & p, double t) { p.c->state.time = t; },
           "The next ticks' time [s] (what a timed attractor, the swing foot, reads).")
      .def("released_site", [](PyController & p, int slot) { return p.c->released_site(slot); },
           "The site the slot's attractor releases from the supports (a swing foot), else -1.")
      .def_prop_ro("size", [](PyController & p) { return (int)p.c->attractors.size(); })
      .def("run", &PyController::run)
      .def("bind", &PyController::bind, nb::arg("x").noconvert(), nb::arg("xd").noconvert(),
           nb::arg("mujoco"),
           "Bind (qpos, qvel) of an MjData or (q, v) of pinocchio (float64, contiguous: no "
           "copy) for run_bound().")
      .def("bind_ctrl", &PyController::bind_ctrl, nb::arg("ctrl").noconvert(), nb::arg("act"),
           nb::arg("per_nm"), "Bind an MjData's ctrl for run_bound(write_ctrl=True).")
      .def("run_bound", &PyController::run_bound,
           "run() on the bound arrays, no locked joint; write_ctrl: "
           "a finite tick's tau_cmd / gear into the bound ctrl.")
      .def("set_mujoco_map", &PyController::set_mujoco_map)
      .def("set_point_sites",
           [](PyController & p, const std::vector<int> & sites) {
             auto & point = p.c->state.site_point;
             std::fill(point.begin(), point.end(), 0);
             for (int s : sites) {
               check(s >= 0 && (size_t)s < point.size(), "set_point_sites: no such site");
               point[s] = 1;
             }
           },
           "The sites that are point feet (3D contacts); every other site is a sole (6D).")
      .def("effort_gradient", &PyController::effort_gradient, nb::arg("q"), nb::arg("v"),
           nb::arg("contacts"), nb::arg("w"),
           "MinEff's effort gradient (nv) at (q, v) with these support bits (tests).")
      .def("profile", &PyController::profile);
  nb::class_<HealthCheck>(m, "HealthCheck")
      .def(nb::init<CArray, CArray, InInts, std::vector<int>, bool>(), nb::arg("qpos").noconvert(),
           nb::arg("qvel").noconvert(), nb::arg("warnings").noconvert(), nb::arg("reset_warnings"),
           nb::arg("floating"))
      .def("clearly_ok", &HealthCheck::clearly_ok, nb::arg("t"), nb::arg("last_time"),
           nb::arg("fall_height"), nb::arg("tilt_deg"),
           "True when Simulation.check_health would find nothing (see cpp/module.cpp).");
  nb::class_<SoleSensors>(m, "SoleSensors")
      .def(nb::init<std::vector<int>, std::vector<int>, double, double, double, double>(),
           nb::arg("sensor_adr"), nb::arg("sole_site"), nb::arg("min_force"),
           nb::arg("flat_height"), nb::arg("persist_s"), nb::arg("persist_height"))
      .def("bind", &SoleSensors::bind, nb::arg("sensordata").noconvert(),
           nb::arg("site_xpos").noconvert(), "Bind an MjData's sensordata and site_xpos.")
      .def("update", &SoleSensors::update, nb::arg("t"),
           "One tick at time t [s]: support bits | touching bits << 32.")
      .def("__copy__", [](const SoleSensors & s) { return SoleSensors(s); })
      .def("__deepcopy__", [](const SoleSensors & s, nb::handle) { return SoleSensors(s); },
           nb::arg("memo"), "A copy: the same feet, parameters and memory (and bound arrays).")
      .def("__eq__",
           [](const SoleSensors & a, const SoleSensors & b) {
             return a.sensor_adr == b.sensor_adr && a.sole_site == b.sole_site &&
                    a.min_force == b.min_force && a.flat_height == b.flat_height &&
                    a.persist_s == b.persist_s && a.persist_height == b.persist_height &&
                    a.last_touch == b.last_touch && a.touch_z == b.touch_z;
           },
           nb::is_operator(), "The same feet, parameters and memory.")
      .def_prop_rw(
          "last_touch", [](SoleSensors & s) { return s.last_touch; },
          [](SoleSensors & s, const std::vector<double> & v) { s.set_memory(s.last_touch, v, "last_touch"); })
      .def_prop_rw(
          "touch_z", [](SoleSensors & s) { return s.touch_z; },
          [](SoleSensors & s, const std::vector<double> & v) { s.set_memory(s.touch_z, v, "touch_z"); });
#ifdef WBMC_LOOP_STEP
  wbmc_loop::bind_loop_step<PyController, SoleSensors, HealthCheck>(m);
#endif
  nb::register_exception_translator([](const std::exception_ptr & p, void *) {
    try {
      std::rethrow_exception(p);
    } catch (const std::invalid_argument & e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
}
