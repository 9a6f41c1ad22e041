"""Each realism knob does exactly what it says, checked against the closed form or
the statistics it promises; off, nothing changes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbmc.realism import Realism, RealismSettings, perturbed_inertias
from wbmc.validation import ValidationError

DT = 1e-3
N = 5


def _realism(**knobs: float) -> Realism:
    qpos_idx = np.arange(7, 7 + N)
    dof_idx = np.arange(6, 6 + N)
    return Realism(RealismSettings(**knobs), N, DT, True, qpos_idx, dof_idx)


def test_off_is_ideal() -> None:
    r = _realism()
    assert not r.acts and not r.senses
    tau = np.linspace(-3, 3, N)
    assert np.array_equal(r.actuate(tau), tau)
    q, v = np.r_[0, 0, 0.5, 1, 0, 0, 0, np.linspace(-1, 1, N)], np.linspace(-2, 2, 6 + N)
    qs, vs = r.sense(q, v)
    assert np.array_equal(qs, q) and np.array_equal(vs, v)


@pytest.mark.parametrize("bandwidth_hz", [5.0, 20.0, 100.0])
def test_the_lag_step_response_is_the_first_order_closed_form(bandwidth_hz: float) -> None:
    r = _realism(torque_bandwidth_hz=bandwidth_hz)
    r.actuate(np.zeros(N))  # settled at 0
    out = np.array([r.actuate(np.ones(N))[0] for _ in range(200)])
    k = np.arange(1, 201)
    closed = 1.0 - np.exp(-2.0 * math.pi * bandwidth_hz * k * DT)
    assert np.allclose(out, closed, rtol=0, atol=1e-12)
    # the time constant: 63.2 % after 1 / (2 pi f)
    k63 = int(np.argmax(out >= 1 - math.exp(-1)))
    assert abs(k63 + 1 - 1 / (2 * math.pi * bandwidth_hz * DT)) <= 1.0


@pytest.mark.parametrize("delay_ms", [1.0, 4.0, 10.0])
def test_the_delay_is_exact_in_ticks(delay_ms: float) -> None:
    r = _realism(torque_delay_ms=delay_ms)
    d = round(delay_ms)
    commands = [np.full(N, float(k)) for k in range(40)]
    out = [r.actuate(c)[0] for c in commands]
    assert out[d:] == [float(k) for k in range(40 - d)]  # tick k applies command k - d
    assert out[:d] == [0.0] * d  # before: the first command, held


def test_the_noise_spread_and_the_bias() -> None:
    r = _realism(torque_noise_nm=2.0, torque_bias_nm=0.5, seed=7)
    samples = np.array([r.actuate(np.zeros(N)) for _ in range(20_000)])
    assert np.allclose(samples.mean(axis=0), 0.5 * r.bias_sign, atol=0.05)
    assert np.allclose(samples.std(axis=0), 2.0, rtol=0.03)
    assert set(np.abs(r.bias_sign)) == {1.0}


def test_encoder_quantisation_and_sensor_noise() -> None:
    r = _realism(encoder_resolution_rad=0.01, velocity_noise_rad_s=0.3, imu_velocity_noise=0.2,
                 imu_orientation_noise_rad=0.02, seed=3)  # fmt: skip
    q = np.r_[0.1, 0.2, 0.5, 1.0, 0.0, 0.0, 0.0, np.array([0.1234, -0.5678, 0.005, 0.0149, 1.0])]
    v = np.zeros(6 + N)
    qs, _ = r.sense(q, v)
    assert np.allclose(qs[7:], [0.12, -0.57, 0.0, 0.01, 1.0], atol=1e-12)  # steps of 0.01
    assert np.array_equal(qs[:3], q[:3])  # the base position is not sensed with noise
    joints, base, tilt = [], [], []
    for _ in range(5000):
        qs, vs = r.sense(q, v)
        joints.append(vs[6:])
        base.append(vs[:6])
        tilt.append(2 * math.acos(min(1.0, abs(qs[3]))))
    assert np.std(joints) == pytest.approx(0.3, rel=0.03)
    assert np.std(base) == pytest.approx(0.2, rel=0.03)
    # a rotation vector N(0, s^2) per axis: its angle's RMS is s sqrt(3)
    assert math.sqrt(np.mean(np.square(tilt))) == pytest.approx(0.02 * math.sqrt(3), rel=0.05)
    assert np.allclose(np.linalg.norm(qs[3:7]), 1.0)


def test_memory_restores_the_next_ticks_exactly() -> None:
    r = _realism(torque_bandwidth_hz=30, torque_delay_ms=3, torque_noise_nm=1.0, seed=11)
    for k in range(20):
        r.actuate(np.full(N, float(k)))
    memory = r.memory()
    ahead = [r.actuate(np.full(N, float(k))) for k in range(20, 40)]
    r.set_memory(memory)
    again = [r.actuate(np.full(N, float(k))) for k in range(20, 40)]
    assert all(np.array_equal(a, b) for a, b in zip(ahead, again, strict=True))


def test_the_seed_makes_a_run_reproducible() -> None:
    a, b = _realism(torque_noise_nm=1.0, seed=5), _realism(torque_noise_nm=1.0, seed=5)
    c = _realism(torque_noise_nm=1.0, seed=6)
    ta, tb, tc = (x.actuate(np.zeros(N)) for x in (a, b, c))
    assert np.array_equal(ta, tb) and not np.array_equal(ta, tc)


def test_the_model_error_draws() -> None:
    masses = np.linspace(0.5, 5.0, 30)
    s = RealismSettings(mass_error=0.2, com_offset_m=0.01, seed=2)
    factor, offset = perturbed_inertias(masses, s)
    assert np.all(np.abs(factor - 1.0) <= 0.2) and np.ptp(factor) > 0.2  # spread over +-20 %
    assert np.allclose(np.linalg.norm(offset, axis=1), 0.01)
    again = perturbed_inertias(masses, s)
    assert np.array_equal(factor, again[0]) and np.array_equal(offset, again[1])


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ({"torque_bandwidth_hz": -1.0}, "realism.torque_bandwidth_hz"),
        ({"torque_delay_ms": float("nan")}, "realism.torque_delay_ms"),
        ({"mass_error": 1.5}, "realism.mass_error"),
        ({"seed": 1.5}, "realism.seed"),
        ({"torque_lag": 3.0}, "realism.torque_lag"),
    ],
)
def test_bad_knobs_are_refused_naming_the_field(table: dict, field: str) -> None:
    with pytest.raises(ValidationError, match=field.replace(".", r"\.")):
        RealismSettings.parse(table)


# --- in the simulation ---------------------------------------------------------------------

SCENES = __import__("pathlib").Path(__file__).resolve().parents[1] / "scenes"


def _scene_sim(**knobs: float):  # noqa: ANN202
    import dataclasses

    from wbmc.scene import load_scene, simulation_from_scene

    scene = load_scene(SCENES / "stand.toml")
    return simulation_from_scene(dataclasses.replace(scene, realism=RealismSettings(**knobs)))


def test_the_model_error_is_the_controllers_only() -> None:
    nominal = _scene_sim()
    sim = _scene_sim(mass_error=0.2, com_offset_m=0.01, payload_kg=3.0, seed=4)
    ctrl_model, plant = sim.controller.robot.pin, sim.model
    nominal_pin = nominal.controller.robot.pin
    masses = [ctrl_model.inertias[i].mass for i in range(1, ctrl_model.njoints)]
    nominal_masses = [nominal_pin.inertias[i].mass for i in range(1, nominal_pin.njoints)]
    assert not np.allclose(masses, nominal_masses)  # the controller's model is off
    assert sim.robot.pin is nominal.robot.pin  # the robot as loaded (and checked) is not
    torso = plant.body(sim.robot.push_body).id
    added = plant.body_mass - nominal.model.body_mass
    assert added[torso] == pytest.approx(3.0) and np.count_nonzero(added) == 1  # the plant
    assert nominal.model is nominal.robot.mj and sim.robot.mj.body_mass[torso] == pytest.approx(
        nominal.model.body_mass[torso]
    )  # the shared model untouched
    # the controller's gravity compensation now differs from the nominal one, same state
    out = sim.step()
    out_nominal = nominal.step()
    assert not np.allclose(out.out.tau_gc, out_nominal.out.tau_gc, atol=1e-3)


def test_the_motors_apply_what_the_actuator_model_gives() -> None:
    sim = _scene_sim(torque_delay_ms=3.0)
    cmds, applied = [], []
    gear = np.asarray(sim.robot.torque_per_ctrl)
    for _ in range(10):
        res = sim.step()
        cmds.append(res.out.tau_cmd.copy())
        applied.append(sim.data.ctrl[sim.robot.mj_act_idx] * gear)
    assert np.allclose(applied[3:], cmds[:7], atol=1e-12)  # 3 ticks late


def test_a_noisy_run_is_reproducible_and_restored_exactly_by_the_history() -> None:
    from wbmc.history import History

    def run(sim, history=None):  # noqa: ANN001, ANN202
        out = []
        for _ in range(300):
            sim.step()
            if history is not None:
                history.after_step(sim)
            out.append(sim.data.qpos.copy())
        return out

    knobs = {"torque_noise_nm": 0.5, "velocity_noise_rad_s": 0.05, "torque_bandwidth_hz": 40.0,
             "torque_delay_ms": 2.0, "encoder_resolution_rad": 0.001, "seed": 9}  # fmt: skip
    sim = _scene_sim(**knobs)
    history = History()
    history.start(sim)
    a = run(sim, history)
    assert all(np.array_equal(x, y) for x, y in zip(a, run(_scene_sim(**knobs)), strict=True))
    history.seek(sim, 137, sim.step)
    assert np.array_equal(sim.data.qpos, a[136])
    for k in range(137, 300):
        sim.step()
        assert np.array_equal(sim.data.qpos, a[k]), k


def test_the_scene_table_round_trips_and_metrics_echo_it(tmp_path) -> None:  # noqa: ANN001
    from wbmc.scene import load_scene, scene_text

    text = (SCENES / "stand.toml").read_text()
    text = text.replace("[hold]", "[realism]\ntorque_bandwidth_hz = 25.0\nseed = 3\n\n[hold]", 1)
    path = tmp_path / "real.toml"
    path.write_text(text)
    scene = load_scene(path)
    assert scene.realism == RealismSettings(torque_bandwidth_hz=25.0, seed=3)
    sim = _scene_sim(torque_bandwidth_hz=25.0, seed=3)
    saved = tmp_path / "saved.toml"
    saved.write_text(scene_text(sim, name="saved"))
    assert load_scene(saved).realism == scene.realism
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("torque_bandwidth_hz = 25.0", "torque_bandwidth_hz = -3.0"))
    with pytest.raises(ValueError, match=r"realism\.torque_bandwidth_hz"):
        load_scene(bad)
