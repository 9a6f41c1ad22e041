// nanobind module `_wbmc_tick`: the compiled tick behind wbmc.compiled.CompiledTick.
// Pinocchio is used header-only; the model arrives as arrays from the Python pinocchio model.
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/multibody/joint.hpp>

#include <chrono>
#include <map>

#include "controller.hpp"

namespace nb = nanobind;
using namespace wbmc;

using CArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using OutMatrix = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using OutBool = nb::ndarray<bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using InBool = nb::ndarray<const bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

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
           OutBool saturated, nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu> state_out) {
    const RobotState & s = c->state;
    const size_t nq = c->model.nq, nv = c->model.nv;
    if (mujoco) {
      check(!mj_qpos_idx.empty(), "run: set_mujoco_map first");
      check(x.size() == mj_nq && xd.size() == mj_nv, "qpos/qvel: MuJoCo sizes expected");
    } else {
      check(x.size() == nq, "q: expected nq values");
      check(xd.size() == nv, "v: expected nv values");
    }
    check(out.shape(0) == 3 + c->attractors.size() && out.shape(1) == (size_t)s.n,
          "out: expected (3 + attractors) x n");
    check(saturated.shape(0) == (size_t)s.n, "saturated: expected n");
    check(state_out.shape(0) == nq + nv + 9 + nv * nv, "state_out: nq + nv + 9 + nv^2");
    check(locked.shape(0) == 0 || locked.shape(0) == (size_t)s.n, "locked: expected 0 or n");
    c->check_configured();
    Eigen::Map<RowMatrixXd> outm(out.data(), out.shape(0), out.shape(1));
    bool finite;
    {
      nb::gil_scoped_release release;
      if (mujoco) {
        from_mujoco(x.data(), xd.data());
      } else {
        q_buf = Eigen::Map<const VectorXd>(x.data(), nq);
        v_buf = Eigen::Map<const VectorXd>(xd.data(), nv);
      }
      finite = c->run(q_buf, v_buf, contacts, touching,
                      locked.shape(0) ? locked.data() : nullptr, active, outm, saturated.data());
      double * so = state_out.data();
      Eigen::Map<VectorXd>(so, nq) = q_buf;
      Eigen::Map<VectorXd>(so + nq, nv) = v_buf;
      Eigen::Map<VectorXd>(so + nq + nv, 6) = s.hg;
      Eigen::Map<VectorXd>(so + nq + nv + 6, 3) = s.com_world;
      Eigen::Map<RowMatrixXd>(so + nq + nv + 9, nv, nv) = s.mass_matrix;
    }
    return finite;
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
    out["velocity_derivative"] = median_us([&] { eg.contact_velocity_derivative(s, s.v); });
    RowMatrixXd rows(3 + ctl.attractors.size(), s.n);
    std::vector<char> sat(s.n);
    out["tick"] = median_us([&] {
      ctl.run(qm, vm, contacts, touching, nullptr, true, rows, reinterpret_cast<bool *>(sat.data()));
    });
    return out;
  }
};

}  // namespace

NB_MODULE(_wbmc_tick, m) {
  m.doc() = "The WBMC tick in C++ (wbmc.compiled); the Python tick is its reference.";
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
      .def("set_memory",
           [](PyController & p, const std::vector<VectorXd> & mem) { p.c->set_memory(mem); },
           "Restores memory(): one vector per slot, each of the size memory() gave.")
      .def("clear", [](PyController & p) { p.c->clear(); })
      .def_prop_ro("size", [](PyController & p) { return (int)p.c->attractors.size(); })
      .def("run", &PyController::run)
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
      .def("profile", &PyController::profile);
  nb::register_exception_translator([](const std::exception_ptr & p, void *) {
    try {
      std::rethrow_exception(p);
    } catch (const std::invalid_argument & e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
}
