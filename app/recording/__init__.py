"""Live Rerun streaming of the controller's signals (torques, joints, measures, CoM, pushes).

A :class:`Recorder` owns one explicit ``rr.RecordingStream`` (never the global one). The control
loop calls :meth:`Recorder.log_tick` every tick (1 kHz); it decimates to ``rate_hz``, copies the
row into preallocated numpy buffers, and sends full buffers in batches with ``send_columns`` on
the ``sim_time`` duration timeline (by default on a background thread, so the loop only pays for
the copy).

Channels (entity paths); a multi-instance ``Scalars`` entity is one series per instance, named
by its static ``SeriesLines``, and costs one ``send_columns`` per batch however many series::

    /tau/<group>              Scalars [N m], one instance per joint; group: every attractor,
                              then gc, total (Eq. 1, before the actuator limits) and cmd
                              (clipped: what the motors get)
    /q                        Scalars [rad], one instance per joint
    /focus                    Scalars [N m], one instance per group: every group's torque on the
                              focus joint (the paper's Fig. 5a), in the groups' colours
    /measures/<name>          Scalars: effort, momentum_joint, momentum_linear, momentum_angular
    /saturation/count         Scalars: joints at their torque limit
    /world/com                Points3D [m]
    /world/pushes             Arrows3D: origin = application point [m], vector = force * scale

Sinks: :meth:`Recorder.save` (.rrd file), :meth:`Recorder.connect_grpc` (an external viewer) and
:meth:`Recorder.serve` (a web viewer on 127.0.0.1). They combine (rerun's ``set_sinks``) but must
all be attached before the first row is sent: rerun re-creates every sink when the set changes,
which would truncate the .rrd file.

Security: rerun-sdk 0.41's ``serve_grpc()`` and ``serve_web_viewer()`` listen on 0.0.0.0 with no
bind argument, so :meth:`Recorder.serve` does not use them: it spawns the bundled ``rerun`` CLI
with ``--bind <host> --serve-web`` (gRPC proxy and web viewer, both on ``host``) and streams to
it as a gRPC client.

The parts, one job each (:class:`Recorder` composes them; callers need only this package):

    entities.py     entity paths, channels, series colours, the viewer blueprint
    tick_logger.py  TickLogger: decimation, rows into buffers, batches sent as columns
    sender.py       Sender: the sending thread, the bounded buffer pool (drops when full),
                    flush and stop with timeouts
    server.py       RerunServer: the ``rerun`` CLI child (ports, temp dir, parent-death signal)
    reader.py       reading an .rrd back (rows, static rows, series)
    recorder.py     Recorder: the stream, its sinks, the public API

Importing this package is cheap: rerun and pyarrow are imported when a :class:`Recorder` is built
or :func:`blueprint` is called, and no server starts before :meth:`Recorder.serve`.
"""

from wbmc.app.recording.entities import (
    COM_PATH,
    FOCUS_PATH,
    MEASURE_LABELS,
    MEASURE_NAMES,
    PUSHES_PATH,
    Q_PATH,
    SATURATION_PATH,
    SIM_TIMELINE,
    TORQUE_EXTRA_GROUPS,
    blueprint,
    channel_paths,
    channels,
    group_color,
    measure_path,
    tau_path,
)
from wbmc.app.recording.reader import read_rrd, read_static, scalar_rows, scalar_series
from wbmc.app.recording.recorder import DEFAULT_GRPC_URL, Recorder
from wbmc.app.recording.sender import Sender, call_with_timeout
from wbmc.app.recording.server import (
    RerunServer,
    ServeUrls,
    remove_stale_tmpdirs,
    rerun_cli_env,
    rerun_cli_path,
)
from wbmc.app.recording.tick_logger import TickLogger

__all__ = [
    "COM_PATH",
    "DEFAULT_GRPC_URL",
    "FOCUS_PATH",
    "MEASURE_LABELS",
    "MEASURE_NAMES",
    "PUSHES_PATH",
    "Q_PATH",
    "SATURATION_PATH",
    "SIM_TIMELINE",
    "TORQUE_EXTRA_GROUPS",
    "Recorder",
    "RerunServer",
    "Sender",
    "ServeUrls",
    "TickLogger",
    "blueprint",
    "call_with_timeout",
    "channel_paths",
    "channels",
    "group_color",
    "measure_path",
    "read_rrd",
    "read_static",
    "remove_stale_tmpdirs",
    "rerun_cli_env",
    "rerun_cli_path",
    "scalar_rows",
    "scalar_series",
    "tau_path",
]
