// The simulation loop's common tick in one call with the GIL released (wbmc/fast_step.py):
// the touch-sensor contact estimate, the compiled tick on the MjData's qpos and qvel, the ctrl
// write, the pushes in force (xfrc_applied, as wbmc.sim.Simulation.apply_pushes), mj_getState
// into the pre-step buffer, mj_step and the health check's common case, tick after tick, up
// to the first tick that needs Python. The same operations in the same order on the same
// doubles as the Python step (wbmc.sim.Simulation.step, the reference): the same trajectory,
// bit for bit (tests/test_loop_step.py).
//
// MuJoCo's C API comes from the library the `mujoco` Python package has loaded already
// (dlopen with RTLD_NOLOAD, then dlsym): no link to it, and the module still imports when its
// version differs from the headers this was built with; then load_mujoco() says why and the
// Python step runs.
#pragma once

#include <dlfcn.h>

#include <chrono>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include <mujoco/mujoco.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "types.hpp"

namespace wbmc_loop {

namespace nb = nanobind;
using wbmc::RowMatrixXd;
using wbmc::VectorXd;

struct MujocoApi {
  void (*step)(const mjModel *, mjData *) = nullptr;
  void (*get_state)(const mjModel *, const mjData *, mjtNum *, int) = nullptr;
  int (*state_size)(const mjModel *, int) = nullptr;
  int (*version)() = nullptr;
  mjfLogHandler (*set_tls_handler)(mjfLogHandler) = nullptr;  // as the mujoco bindings do
  mjfLogHandler (*global_handler)() = nullptr;
  std::string why = "load_mujoco() not called";  // empty: usable
};

inline MujocoApi & api() {
  static MujocoApi a;
  return a;
}

// Resolve the C API from the already loaded library at `path` (the mujoco package's
// libmujoco.so.*): its functions, and its version the headers' (mj_version() ==
// mjVERSION_HEADER, so that mjModel's and mjData's layouts are the ones compiled here).
// Returns "" when usable, else why not.
inline std::string load_mujoco(const std::string & path) {
  MujocoApi a;
  void * lib = dlopen(path.c_str(), RTLD_NOLOAD | RTLD_NOW);
  if (lib == nullptr) {
    a.why = "libmujoco is not loaded from " + path;
  } else {
    auto sym = [&](const char * name) { return dlsym(lib, name); };
    a.step = reinterpret_cast<decltype(a.step)>(sym("mj_step"));
    a.get_state = reinterpret_cast<decltype(a.get_state)>(sym("mj_getState"));
    a.state_size = reinterpret_cast<decltype(a.state_size)>(sym("mj_stateSize"));
    a.version = reinterpret_cast<decltype(a.version)>(sym("mj_version"));
    a.set_tls_handler = reinterpret_cast<decltype(a.set_tls_handler)>(sym("_mjPRIVATE_setTlsLogHandler"));
    a.global_handler = reinterpret_cast<decltype(a.global_handler)>(sym("_mjPRIVATE_getGlobalLogHandler"));
    dlclose(lib);  // (RTLD_NOLOAD: only the reference just taken; the package keeps it loaded)
    if (!a.step || !a.get_state || !a.state_size || !a.version || !a.set_tls_handler ||
        !a.global_handler) {
      a.why = "libmujoco at " + path + " lacks a function the loop step calls";
    } else if (a.version() != mjVERSION_HEADER) {
      a.why = "MuJoCo " + std::to_string(a.version()) + " is loaded, the loop step was built for " +
              std::to_string(mjVERSION_HEADER) + "; reinstall wbmc (pip install -e .)";
    } else {
      a.why.clear();
    }
  }
  if (a.why.empty() || !api().why.empty()) api() = a;  // (a failed look never undoes a good one)
  return a.why;
}

// mj_step with MuJoCo's errors caught as the Python bindings catch them (a thread-local log
// handler that jumps back here; warnings go on to the previous handler). No C++ object with a
// destructor lives across the setjmp.
inline thread_local std::jmp_buf t_error_jump;
inline thread_local char t_error_message[2048];
inline thread_local mjfLogHandler t_forward = nullptr;

inline void on_mujoco_message(const mjLogMessage * msg) {
  if (msg->level != mjLOG_ERROR) {
    if (t_forward != nullptr) t_forward(msg);
    return;
  }
  if (msg->func != nullptr)
    std::snprintf(t_error_message, sizeof t_error_message, "%s: %s", msg->func, msg->subject);
  else
    std::snprintf(t_error_message, sizeof t_error_message, "%s", msg->subject);
  std::longjmp(t_error_jump, 1);
}

inline bool guarded_step(const mjModel * m, mjData * d) {
  const MujocoApi & a = api();
  const mjfLogHandler prev = a.set_tls_handler(&on_mujoco_message);
  const mjfLogHandler old_forward = t_forward;
  t_forward = prev != nullptr ? prev : a.global_handler();
  if (setjmp(t_error_jump) == 0) {
    a.step(m, d);
    t_forward = old_forward;
    a.set_tls_handler(prev);
    return true;
  }
  t_forward = old_forward;
  a.set_tls_handler(prev);
  return false;
}

// Why run() stopped.
enum Stop : int {
  kDone = 0,     // max_ticks done, or the next tick needs Python (a scene event is due)
  kLogged = 1,   // the last tick is one the on_step logger acts on
  kFault = 2,    // the controller's output is not finite: that tick applied nothing
  kHealth = 3,   // the last tick's state is not clearly healthy: Python's check decides
  kMjError = 4,  // mj_step raised a MuJoCo error (the message is returned)
};

using Pushes = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Flags = nb::ndarray<bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Rows = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Vector = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

// One simulation's loop step: its MjModel and MjData (addresses from Python, kept alive by
// the handles), its compiled controller, touch sensors and health check.
template <typename Controller, typename Sensors, typename Health>
struct LoopStep {
  nb::object model_obj, data_obj, controller_obj, sensors_obj, health_obj;
  const mjModel * m;
  mjData * d;
  Controller * ctl;
  Sensors * sensors;
  Health * health;
  std::vector<unsigned long long> foot_bit;  // per foot: its site's bit in the controller's masks
  Vector pre_state;  // mj_getState(mjSTATE_INTEGRATION) before each step

  LoopStep(nb::object model, nb::object data, nb::object controller, nb::object sensors_,
           nb::object health_, std::vector<unsigned long long> foot_bits, Vector pre)
  : model_obj(model), data_obj(data), controller_obj(controller), sensors_obj(sensors_),
    health_obj(health_), foot_bit(std::move(foot_bits)), pre_state(pre) {
    if (!api().why.empty()) throw std::invalid_argument("loop step: " + api().why);
    m = reinterpret_cast<const mjModel *>(nb::cast<uintptr_t>(model.attr("_address")));
    d = reinterpret_cast<mjData *>(nb::cast<uintptr_t>(data.attr("_address")));
    ctl = nb::cast<Controller *>(controller);
    sensors = nb::cast<Sensors *>(sensors_);
    health = nb::cast<Health *>(health_);
    if (foot_bit.size() != sensors->sensor_adr.size())
      throw std::invalid_argument("loop step: one site bit per foot expected");
    if (pre_state.shape(0) != (size_t)api().state_size(m, mjSTATE_INTEGRATION))
      throw std::invalid_argument("loop step: the pre-step buffer has the wrong size");
    if (ctl->mj_qpos_idx.empty() || ctl->mj_nq != (size_t)m->nq || ctl->mj_nv != (size_t)m->nv)
      throw std::invalid_argument("loop step: the controller's MuJoCo map is not this model's");
    if (ctl->ctrl_act.empty() || ctl->bound_ctrl.data() != d->ctrl)
      throw std::invalid_argument("loop step: the controller's ctrl is not this data's");
    if (!sensors->bound || sensors->sensordata.data() != d->sensordata ||
        health->qpos.data() != d->qpos || health->qvel.data() != d->qvel)
      throw std::invalid_argument("loop step: the sensors and health check are not this data's");
  }

  // The last tick's controller output (CompiledTick.run's buffers: rows [gc, total, cmd, per
  // slot] (3 + K x n), saturated (n), state [q, v, hg, com, M]), written by each run().
  Rows out;
  Flags saturated;
  Vector state_out;
  bool have_outputs = false;

  RowMatrixXd rows_scratch;
  std::vector<char> sat_scratch;

  void write_state() {  // the controller's state now into state_out
    const auto & c = *ctl->c;
    const size_t nq = c.model.nq, nv = c.model.nv;
    double * so = state_out.data();
    Eigen::Map<VectorXd>(so, nq) = ctl->q_buf;
    Eigen::Map<VectorXd>(so + nq, nv) = ctl->v_buf;
    Eigen::Map<VectorXd>(so + nq + nv, 6) = c.state.hg;
    Eigen::Map<VectorXd>(so + nq + nv + 6, 3) = c.state.com_world;
    Eigen::Map<RowMatrixXd>(so + nq + nv + 9, nv, nv) = c.state.mass_matrix;
  }

  void set_outputs(Rows out_, Flags saturated_, Vector state_) {
    auto & c = *ctl->c;
    const size_t nq = c.model.nq, nv = c.model.nv;
    if (out_.shape(0) != 3 + c.attractors.size() || out_.shape(1) != (size_t)c.state.n ||
        saturated_.shape(0) != (size_t)c.state.n || state_.shape(0) != nq + nv + 9 + nv * nv)
      throw std::invalid_argument("loop step: output buffers of the wrong size");
    out = out_;
    saturated = saturated_;
    state_out = state_;
    have_outputs = true;
  }

  // The pushes in force: (k x 6) [body id, force (3) [N], start [s], duration [s]], `alive`
  // (those not yet over, updated by run()) and, for run()'s last tick, `active` and `xipos`
  // (k x 3), the pushed body's CoM then [m].
  Pushes pushes;
  Flags alive, active;
  Rows xipos;
  size_t n_pushes = 0;

  void set_pushes(Pushes table, Flags alive_, Flags active_, Rows xipos_) {
    const size_t k = table.shape(0);
    if ((k && table.shape(1) != 6) || alive_.shape(0) != k || active_.shape(0) != k ||
        xipos_.shape(0) != k || (k && xipos_.shape(1) != 3))
      throw std::invalid_argument("loop step: pushes (k x 6), alive, active, xipos (k x 3)");
    for (size_t p = 0; p < k; ++p) {
      const double body = table.data()[6 * p];
      if (!(body >= 0 && body < m->nbody)) throw std::invalid_argument("loop step: no such body");
    }
    pushes = table;
    alive = alive_;
    active = active_;
    xipos = xipos_;
    n_pushes = k;
  }

  // Up to max_ticks ticks. Stops before a tick at which the event at event_t is due
  // (event_t <= time + 1e-9, Simulation.step's test), after a tick whose time is outside the
  // logger's idle window [idle_lo, idle_hi), and at a fault, an unclear health or a MuJoCo
  // error. Returns (ticks done, stop, last_time [s], pushed_last_tick, the last good tick's
  // sensor bits (SoleSensors.update's) and the last tick's (a faulty one's), the rows not
  // finite at a fault (bit r: row r), the last tick's controller time [ns] (-1 unless
  // `timed`: the clock is read only for the ticks the loop samples), MuJoCo's error message).
  // The outputs hold the last good tick's (untouched when none was).
  std::tuple<int, int, double, bool, unsigned long long, unsigned long long, unsigned long long,
             long long, std::string>
  run(int max_ticks, double event_t, double idle_lo, double idle_hi, double last_time,
      double fall_height, double tilt_deg, bool pushed_last_tick, bool timed) {
    if (!have_outputs) throw std::invalid_argument("loop step: set_outputs first");
    auto & c = *ctl->c;
    const auto & s = c.state;
    const size_t k = n_pushes;
    if (out.shape(0) != 3 + c.attractors.size())
      throw std::invalid_argument("loop step: the attractors changed: set_outputs again");
    c.check_configured();
    int ticks = 0, stop = kDone;
    unsigned long long last_bits = 0, fault_bits = 0, bad_rows = 0;
    long long tick_ns = 0;
    std::string error;
    {
      nb::gil_scoped_release release;
      // each tick's output in scratch buffers, copied out once the tick is good: after a
      // fault the buffers still hold the last good tick's (the Python step's last result)
      rows_scratch.resize(out.shape(0), out.shape(1));
      sat_scratch.resize(s.n);
      const double * push = pushes.data();
      bool * is_alive = alive.data();
      bool * is_active = active.data();
      const int n_act = (int)ctl->ctrl_act.size();
      while (ticks < max_ticks) {
        const double t = d->time;
        if (event_t <= t + 1e-9) break;  // a scene event first (Python)
        const auto t0 = timed ? std::chrono::steady_clock::now()
                              : std::chrono::steady_clock::time_point();
        const unsigned long long bits = sensors->update(t);
        unsigned long long contacts = 0, touching = 0;
        for (size_t i = 0; i < foot_bit.size(); ++i) {
          if ((bits >> i) & 1ULL) contacts |= foot_bit[i];
          if ((bits >> (32 + i)) & 1ULL) touching |= foot_bit[i];
        }
        // a swing foot's sole is no support while it swings (WbmcController._tick: released
        // from the supports, still "touching" for FootLanding), read before the tick as there
        for (const auto & a : c.attractors) {
          const int site = a->released_site();
          if (site >= 0) {
            contacts &= ~(1ULL << site);
            touching |= 1ULL << site;
          }
        }
        c.state.time = t;  // (Controller::set_time: the swing foot times its swing)
        ctl->from_mujoco(d->qpos, d->qvel);
        fault_bits = bits;
        if (!c.run(ctl->q_buf, ctl->v_buf, contacts, touching, nullptr, true, rows_scratch,
                   reinterpret_cast<bool *>(sat_scratch.data()))) {
          for (Eigen::Index r = 0; r < rows_scratch.rows(); ++r)
            if (!rows_scratch.row(r).allFinite()) bad_rows |= 1ULL << std::min<Eigen::Index>(r, 63);
          stop = kFault;
          break;
        }
        last_bits = bits;
        Eigen::Map<RowMatrixXd>(out.data(), out.shape(0), out.shape(1)) = rows_scratch;
        std::copy(sat_scratch.begin(), sat_scratch.end(), saturated.data());
        write_state();
        const double * cmd = out.data() + 2 * out.shape(1);
        for (int i = 0; i < n_act; ++i) d->ctrl[ctl->ctrl_act[i]] = cmd[i] * ctl->ctrl_per_nm[i];
        tick_ns = timed ? std::chrono::duration_cast<std::chrono::nanoseconds>(
                              std::chrono::steady_clock::now() - t0).count()
                        : -1;
        bool any_alive = false;
        for (size_t p = 0; p < k; ++p) any_alive = any_alive || is_alive[p];
        if (any_alive || pushed_last_tick) {  // Simulation.apply_pushes
          std::memset(d->xfrc_applied, 0, sizeof(mjtNum) * 6 * m->nbody);
          pushed_last_tick = any_alive;
          for (size_t p = 0; p < k; ++p) {
            is_active[p] = false;
            if (!is_alive[p]) continue;
            const double * q = push + 6 * p;
            const int body = (int)q[0];
            if (q[4] <= t && t < q[4] + q[5]) {
              for (int j = 0; j < 3; ++j) d->xfrc_applied[6 * body + j] += q[1 + j];
              for (int j = 0; j < 3; ++j) xipos.data()[3 * p + j] = d->xipos[3 * body + j];
              is_active[p] = true;
            }
          }
          for (size_t p = 0; p < k; ++p)
            if (is_alive[p]) is_alive[p] = t < push[6 * p + 4] + push[6 * p + 5];
        } else {
          for (size_t p = 0; p < k; ++p) is_active[p] = false;
        }
        api().get_state(m, d, pre_state.data(), mjSTATE_INTEGRATION);
        if (!guarded_step(m, d)) {
          error = t_error_message;
          stop = kMjError;
          break;
        }
        ++ticks;
        if (!health->clearly_ok(d->time, last_time, fall_height, tilt_deg)) {
          stop = kHealth;
          break;
        }
        last_time = d->time;
        if (!(idle_lo <= t && t < idle_hi)) {
          stop = kLogged;
          break;
        }
      }
    }
    return {ticks, stop, last_time, pushed_last_tick, last_bits, fault_bits, bad_rows, tick_ns,
            error};
  }
};

template <typename Controller, typename Sensors, typename Health>
void bind_loop_step(nb::module_ & m) {
  using L = LoopStep<Controller, Sensors, Health>;
  m.attr("MJVERSION_HEADER") = mjVERSION_HEADER;
  m.def("load_mujoco", &load_mujoco, nb::arg("path"),
        "Resolve MuJoCo's C API from the loaded library at path: '' when usable, else why not.");
  nb::class_<L>(m, "LoopStep")
      .def(nb::init<nb::object, nb::object, nb::object, nb::object, nb::object,
                    std::vector<unsigned long long>, Vector>(),
           nb::arg("model"), nb::arg("data"), nb::arg("controller"), nb::arg("sensors"),
           nb::arg("health"), nb::arg("foot_bits"), nb::arg("pre_state").noconvert())
      .def("set_outputs", &L::set_outputs, nb::arg("out").noconvert(),
           nb::arg("saturated").noconvert(), nb::arg("state_out").noconvert())
      .def("set_pushes", &L::set_pushes, nb::arg("pushes"), nb::arg("alive").noconvert(),
           nb::arg("active").noconvert(), nb::arg("xipos").noconvert())
      .def("run", &L::run, nb::arg("max_ticks"), nb::arg("event_t"), nb::arg("idle_lo"),
           nb::arg("idle_hi"), nb::arg("last_time"), nb::arg("fall_height"),
           nb::arg("tilt_deg"), nb::arg("pushed_last_tick"), nb::arg("timed"),
           "Up to max_ticks loop steps with the GIL released (see cpp/loop_step.hpp).");
}

}  // namespace wbmc_loop
