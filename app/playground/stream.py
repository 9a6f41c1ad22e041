"""The playground's Rerun stream: the recorder started as ``--rerun`` asks (embedded server,
an external viewer, off; optionally saved to a file) and fed from the loop thread, never
waiting on it (a full buffer drops the row). The embedded server listens on ``--rerun-host``
(loopback by default, whatever ``--host`` is)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from wbmc.app.playground.security import check_port_free

if TYPE_CHECKING:
    from wbmc.app.playground.app import PlaygroundConfig

    from wbmc.sim import Simulation, StepResult


class RerunStream:
    """``recorder`` (None when Rerun is off and nothing is saved) and ``urls`` (the embedded
    viewer's, else None)."""

    def __init__(self, cfg: PlaygroundConfig) -> None:
        self.cfg = cfg
        self.recorder: Any = None
        self.urls: Any = None

    def start(self, joint_names: tuple[str, ...], attractors: tuple[str, ...], focus: str) -> None:
        cfg = self.cfg
        if cfg.rerun == "off" and cfg.save_rrd is None:
            return
        from wbmc.app.recording import Recorder

        self.recorder = Recorder(
            joint_names,
            attractors,
            rate_hz=cfg.log_rate_hz,
            max_wait_s=0.0,  # the loop never waits on Rerun: a full buffer drops the row
            focus_joint=focus,
        )
        if cfg.save_rrd is not None:
            self.recorder.save(cfg.save_rrd)
        if cfg.rerun == "embedded":
            # loopback unless --rerun-host asks (not --host: the page's token does not cover
            # the Rerun ports)
            check_port_free(cfg.rerun_host, cfg.rerun_grpc_port, "--rerun-grpc-port")
            check_port_free(cfg.rerun_host, cfg.rerun_web_port, "--rerun-web-port")
            self.urls = self.recorder.serve(
                host=cfg.rerun_host,
                grpc_port=cfg.rerun_grpc_port,
                web_port=cfg.rerun_web_port,
                server_memory_limit=cfg.rerun_memory_limit,
            )
        elif cfg.rerun == "external":
            self.recorder.connect_grpc(cfg.rerun_url)

    def __call__(self, sim: Simulation, res: StepResult) -> None:
        self.on_step(sim, res)

    def idle_window(self) -> tuple[float, float]:
        """[lo, hi) of sim time [s] in which :meth:`on_step` does nothing (the recorder's
        decimation; always without a recorder): the loop hands it only the other ticks."""
        rec = self.recorder
        return (-math.inf, math.inf) if rec is None else rec.idle_window()

    def on_step(self, sim: Simulation, res: StepResult) -> None:
        """In the loop thread: stream the tick (decimated by the recorder). A scene with
        another attractor set or robot gets the recorder's channels rebuilt first."""
        rec = self.recorder
        if rec is None:
            return
        joints = sim.robot.joint_names
        if tuple(res.out.tau_attractors) != rec.attractor_names or joints != rec.joint_names:
            rec.set_attractors(
                tuple(res.out.tau_attractors), joints, sim.robot.studied_joint_among(joints)
            )
        if rec.wants(res.state.time):
            from wbmc.measures import measures

            rec.log_tick(
                res.state.time, res.out, res.state.q_joints, measures(res.state), res.pushes
            )
