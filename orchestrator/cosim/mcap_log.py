"""MCAP logging: the observers that write a run's signals, to a file and live.

One channel per instance (``/<instance>``, protobuf messages ``fuzzyslip.<instance>``
from :mod:`fuzzyslip.signal_codec`: the simulated time ``t`` and every logged Real
output, units and descriptions in the channel metadata), plus ``/<instance>/pose`` as
``foxglove.PoseInFrame`` for the instances whose planar pose the caller names (the robot and
its reference, for our scenarios) so Foxglove's 3D panel shows them. The Foxglove SDK writes
the file (zstd chunks) and serves the live view; ``flush()`` closes the chunk in progress so
the file on disk holds every message up to that point. Metadata records the scenario, the FMUs, package versions, the
command line, the time base and, at the end, how the run finished.

Message log times are the wall-clock start of the run plus the simulated time since the
start (``time_base="wall"``, so Foxglove shows a real date) or the simulated time itself
(``"sim"``); the messages carry the simulated time either way, and readers use that.
"""

from __future__ import annotations

import functools
import json
import math
import operator
import platform
import struct
import sys
import threading
import time as wallclock
import zipfile
from collections import deque
from importlib import metadata as pkg_metadata
from itertools import repeat
from pathlib import Path

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import PoseInFrame, SceneUpdate
from foxglove.websocket import ServerListener

from .errors import FuzzyslipError, folder_failure
from .frames import FrameEncoder, scene_update
from .log_file import VARIABLE_MAP_RECORD
from .log_options import TIME_BASES
from .log_sink import LogSink
from .signal_codec import SignalCodec, varint

PROFILE = "fuzzyslip"
CHUNK_SIZE = 512 * 1024
LOG_RECORD = "fuzzyslip.log"
COUPLING_RECORD = "fuzzyslip.coupling"  # the algebraic loops and what the run did with them
POSE_FRAME = "world"
# The pose channels feed Foxglove's 3D view, for which 100 poses per simulated second are
# plenty; the signal channels keep every logged step (plots, readers).
POSE_PERIOD_S = 0.01
# The frame transforms of a robot's body and wheels: video rate (their messages, five frames
# each, cost several times a pose's to encode and write)
FRAME_PERIOD_S = 0.04
# --live-wait: the run starts once a client's subscriptions have been quiet this long (wall s)
SUBSCRIPTIONS_SETTLE_S = 0.1
# [logging].compression -> the SDK's chunk compression
COMPRESSIONS = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}


def package_versions() -> dict:
    """The versions of Python and of the packages a run depends on (the log's metadata)."""
    return dict(_package_versions())


@functools.cache
def _package_versions() -> dict:  # they do not change while a process runs
    versions = {"python": platform.python_version()}
    for name in ("fuzzyslip", "fmpy", "pythonfmu", "mcap", "foxglove-sdk", "numpy", "scipy"):
        try:
            versions[name] = pkg_metadata.version(name)
        except pkg_metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


class PoseEncoder:
    """``foxglove.PoseInFrame`` messages (planar pose, frame ``world``) without per-field objects.

    The SDK's message objects cost about 8 us a pose; this writes the same protobuf bytes
    (checked against the schema by the tests) from a precompiled struct: the timestamp,
    then ``frame_id``, then the pose with every field present.
    """

    schema = PoseInFrame.get_schema()
    _FRAME = b"\x12" + bytes([len(POSE_FRAME)]) + POSE_FRAME.encode()
    # Pose{position: Vector3{x, y, z}, orientation: Quaternion{x, y, z, w}}: tag, length, then
    # tag + double per field; the constants are the tags and the nested lengths (27, 36)
    _POSE = struct.Struct("<BBBBBdBdBdBBBdBdBdBd")
    _POSE_LENGTH = _POSE.size - 2

    @staticmethod
    def timestamp(stamp_ns: int) -> bytes:
        """The ``timestamp`` field (google.protobuf.Timestamp) for a log time in ns."""
        body = b"\x08" + varint(stamp_ns // 1_000_000_000) + b"\x10" + varint(stamp_ns % 1_000_000_000)
        return b"\x0a" + bytes([len(body)]) + body

    def encode(self, timestamp: bytes, x: float, y: float, phi: float) -> bytes:
        pose = self._POSE.pack(
            0x1A,
            self._POSE_LENGTH,
            0x0A,
            27,
            0x09,
            x,
            0x11,
            y,
            0x19,
            0.0,
            0x12,
            36,
            0x09,
            0.0,
            0x11,
            0.0,
            0x19,
            math.sin(phi / 2),
            0x21,
            math.cos(phi / 2),
        )
        return timestamp + self._FRAME + pose


class LogLayout:
    """What is logged: a codec per instance and the pose channels, shared by the file and the live view.

    Parameters
    ----------
    channels : dict
        Instance name -> list of :class:`~fuzzyslip.signal_codec.Signal`, in buffer order.
    poses : dict
        Instance name -> the names of its x [m], y [m] and heading [rad] outputs, for a pose
        channel (an instance that does not log all three gets none).
    log_intervals : dict
        Instance name -> simulated time between two of its logged steps [s]; its pose is
        logged every ``pose_every[name]`` of them (every POSE_PERIOD_S, or every logged step
        if they are further apart): on the grid ``start_time + j * pose_every * interval``.
    start_time : float
        The run's start [s], where every grid begins.
    frames : dict or None
        Instance name -> (frames, shapes) (:mod:`~fuzzyslip.cosim.frames`): its frame transforms,
        logged every FRAME_PERIOD_S, and the shapes drawn in them (an instance that does not log
        every output its frames name gets none).
    """

    def __init__(
        self, channels: dict, poses: dict, log_intervals: dict, start_time: float = 0.0, frames: dict | None = None
    ):
        self.codecs = {name: SignalCodec(name, signals) for name, signals in channels.items()}
        self.start_time = start_time
        self.log_intervals = dict(log_intervals)
        self.pose_every = {
            name: max(1, int(round(POSE_PERIOD_S / interval))) for name, interval in log_intervals.items()
        }
        self.poses = {}
        for inst, variables in poses.items():
            names = [s.name for s in channels.get(inst, ())]
            if all(v in names for v in variables):
                self.poses[inst] = [names.index(v) for v in variables]
        self.frames = {}
        for inst, (moving, shapes) in (frames or {}).items():
            encoder = FrameEncoder.of(moving, [s.name for s in channels.get(inst, ())])
            if encoder is not None:
                self.frames[inst] = (encoder, shapes)

    def on_pose_grid(self, name: str, period: float = POSE_PERIOD_S):
        """``t -> bool``: whether simulated time ``t`` (one of the instance's logged points) is on
        its pose grid (of ``period``: FRAME_PERIOD_S for its frames). Decided by the time, not by
        counting calls, so that the live view, which sends only some steps, puts its poses at
        the log's pose times."""
        t0, interval, every = self.start_time, self.log_intervals[name], self._every(name, period)

        def on_grid(t: float) -> bool:
            return round((t - t0) / interval) % every == 0

        return on_grid

    def pose_grid_mask(self, name: str, times, period: float = POSE_PERIOD_S) -> np.ndarray:
        """:meth:`on_pose_grid` of many times at once (numpy rounds half to even, as ``round`` does)."""
        t0, interval, every = self.start_time, self.log_intervals[name], self._every(name, period)
        return np.rint((np.asarray(times) - t0) / interval) % every == 0

    def _every(self, name: str, period: float) -> int:
        return self.pose_every[name] * max(1, int(round(period / POSE_PERIOD_S)))


class FoxgloveChannels:
    """The layout's channels in one Foxglove SDK context, and what writes one step into them.

    ``encode[name](t, values, typed)`` is instance ``name``'s message for a step
    (:meth:`~fuzzyslip.cosim.signal_codec.SignalCodec.encode`), ``message[name](payload,
    stamp_ns, None)`` writes it to its channel and, for an instance with a pose,
    ``pose[name](t, stamp_ns, values)`` writes its pose if ``t`` is on its pose grid. One bound
    function per instance keeps the per-step path short.
    """

    def __init__(self, layout: LogLayout, context):
        pose_schema = foxglove.Schema(
            name=PoseEncoder.schema.name, encoding=PoseEncoder.schema.encoding, data=PoseEncoder.schema.data
        )
        self._poses = PoseEncoder()
        self._stamp, self._timestamp = None, b""
        self.layout = layout
        self.encode, self.message, self.pose = {}, {}, {}
        self._pose_log: dict = {}
        self._frame_log: dict = {}
        for name, codec in layout.codecs.items():
            channel = foxglove.Channel(
                f"/{name}",
                message_encoding="protobuf",
                context=context,
                schema=foxglove.Schema(name=codec.schema_name, encoding="protobuf", data=codec.schema_data),
                metadata=codec.channel_metadata(),
            )
            self.encode[name], self.message[name] = codec.encode, channel.base.log
            if name in layout.poses:
                pose = foxglove.Channel(
                    f"/{name}/pose",
                    message_encoding="protobuf",
                    context=context,
                    schema=pose_schema,
                    metadata={"fuzzyslip.source": json.dumps([f"{name}.{v}" for v in _pose_variables(layout, name)])},
                )
                self.pose[name] = self._pose_on_grid(pose.base.log, layout.poses[name], layout.on_pose_grid(name))
                self._pose_log[name] = pose.base.log
            if name in layout.frames:
                self._frame_log[name] = self._frames_channels(name, context)
                self.pose[name] = self._frames_on_grid(
                    name, self.pose.get(name), layout.on_pose_grid(name, FRAME_PERIOD_S)
                )

    def _pose_on_grid(self, log_pose, index, on_grid):
        ix, iy, iphi = index

        def log_step(t, stamp_ns, values):
            if on_grid(t):
                if stamp_ns != self._stamp:  # one timestamp encoding per step, shared by the poses
                    self._stamp, self._timestamp = stamp_ns, PoseEncoder.timestamp(stamp_ns)
                log_pose(self._poses.encode(self._timestamp, values[ix], values[iy], values[iphi]), stamp_ns, None)

        return log_step

    def _frames_channels(self, name: str, context):
        """``/<name>/tf`` and ``/<name>/scene``: the transforms channel's log, and what writes
        the scene's shapes (once, before the first transforms)."""
        shapes = self.layout.frames[name][1]
        tf, scene = (
            foxglove.Channel(
                f"/{name}/{topic}",
                message_encoding="protobuf",
                context=context,
                schema=foxglove.Schema(name=schema.name, encoding=schema.encoding, data=schema.data),
            )
            for topic, schema in (("tf", FrameEncoder.schema), ("scene", SceneUpdate.get_schema()))
        )
        pending = [bool(shapes)]

        def write_scene(stamp_ns):
            if pending[0]:
                pending[0] = False
                scene.base.log(scene_update(name, shapes, stamp_ns), stamp_ns, None)

        return tf.base.log, write_scene

    def _frames_on_grid(self, name: str, pose, on_grid):
        (log_tf, write_scene), encoder = self._frame_log[name], self.layout.frames[name][0]

        def log_step(t, stamp_ns, values):
            if pose is not None:
                pose(t, stamp_ns, values)
            if on_grid(t):
                write_scene(stamp_ns)
                log_tf(encoder.encode(stamp_ns, values), stamp_ns, None)

        return log_step

    def write_block(self, block, time_base: TimeBase) -> None:
        """Write a block of points (:meth:`~fuzzyslip.cosim.interfaces.Observer.observe_block`):
        the messages, in the order, that :meth:`encode`, ``message`` and ``pose`` write step by
        step; each instance's messages encoded at once and the log times computed at once."""
        if not shares_points(block):  # multi-rate: point by point
            rows = {name: rows for name, _, _, rows in block}
            for t, name, i in block_rows(block):
                stamp = time_base.stamp(t)
                self.message[name](self.encode[name](t, rows[name][i]), stamp, None)
                if name in self.pose:
                    self.pose[name](t, stamp, rows[name][i])
            return
        # every point writes, per instance in order, its message, then its pose if it has one on
        # this point: a (points, writes per point) table of the calls, flattened, without the
        # poses off the grid, and called from C (map), not from a Python loop per message
        times = block[0][2]
        stamps = time_base.stamps(times)
        functions: list = []  # what writes each column's messages: a channel's log, or a frames writer
        payloads: list = []
        written: list = []
        timestamps: dict = {}  # a pose timestamp encoded once per point
        for name, _, _, rows in block:
            functions.append(self.message[name])
            payloads.append(self.layout.codecs[name].encode_rows(times, rows))
            written.append(np.ones(len(times), dtype=bool))
            if name in self._pose_log:
                on_grid = self.layout.pose_grid_mask(name, times)
                functions.append(self._pose_log[name])
                payloads.append(self._poses_of_block(name, stamps, rows, on_grid, timestamps))
                written.append(on_grid)
            if name in self._frame_log:
                on_grid = self.layout.pose_grid_mask(name, times, FRAME_PERIOD_S)
                tf, scene = self._frame_log[name]
                points = np.flatnonzero(on_grid).tolist()
                if points:  # the scene goes out with the first transforms
                    scene(stamps[points[0]])
                encoded = self.layout.frames[name][0].encode_rows([stamps[i] for i in points], rows[on_grid])
                messages: list = [None] * len(times)
                for i, message in zip(points, encoded):
                    messages[i] = message
                functions.append(tf)
                payloads.append(messages)
                written.append(on_grid)
        table = np.empty((len(times), len(payloads)), dtype=object)
        for column, values in enumerate(payloads):
            table[:, column] = values
        mask = np.column_stack(written).ravel()
        calls = np.broadcast_to(np.array(functions, dtype=object), table.shape).ravel()[mask]
        stamp_of_call = np.repeat(np.asarray(stamps, dtype=np.int64), len(payloads))[mask].tolist()
        deque(map(operator.call, calls, table.ravel()[mask], stamp_of_call, repeat(None)), maxlen=0)

    def _poses_of_block(self, name: str, stamps, rows, on_grid, timestamps: dict) -> list:
        """The pose messages of a block's points on the pose grid (None at the others)."""
        ix, iy, iphi = self.layout.poses[name]
        poses: list = [None] * len(stamps)
        for i in np.flatnonzero(on_grid).tolist():
            stamp = stamps[i]
            if stamp not in timestamps:
                timestamps[stamp] = PoseEncoder.timestamp(stamp)
            poses[i] = self._poses.encode(timestamps[stamp], rows[i, ix], rows[i, iy], rows[i, iphi])
        return poses


def shares_points(block) -> bool:
    """Whether every instance of an observed block is logged at the same points (no multi-rate)."""
    return all(points == block[0][1] for _, points, _, _ in block)


def block_rows(block):
    """The rows of an observed block (:meth:`~fuzzyslip.cosim.interfaces.Observer.observe_block`)
    as ``(t, name, index)``, in the order the step-by-step observation gives them: by point,
    instances in the block's order within a point."""
    if shares_points(block):
        names = [name for name, _, _, _ in block]
        return [(t, name, i) for i, t in enumerate(block[0][2]) for name in names]
    order = sorted(
        (point, position, i) for position, (_, points, _, _) in enumerate(block) for i, point in enumerate(points)
    )
    return [(block[position][2][i], block[position][0], i) for _, position, i in order]


def _pose_variables(layout: LogLayout, inst: str) -> list[str]:
    signals = layout.codecs[inst].signals
    return [signals[i].name for i in layout.poses[inst]]


class TimeBase:
    """Simulated time -> message log time in ns (see the module docstring)."""

    def __init__(self, kind: str, start_time: float):
        if kind not in TIME_BASES:
            raise FuzzyslipError(f"--log-time: '{kind}' is not one of {', '.join(TIME_BASES)}")
        if kind == "sim" and start_time < 0:
            raise FuzzyslipError(
                f"--log-time sim: the run starts at t = {start_time:g} s; MCAP log times "
                f"cannot be negative (use --log-time wall)"
            )
        self.kind, self.start_time = kind, start_time
        self.origin_ns = wallclock.time_ns() if kind == "wall" else int(round(start_time * 1e9))

    def stamp(self, t: float) -> int:
        return self.origin_ns + int(round((t - self.start_time) * 1e9))

    def stamps(self, times) -> list[int]:
        """:meth:`stamp` of many times at once (numpy rounds half to even, as ``round`` does)."""
        offsets = np.rint((np.asarray(times, dtype=float) - self.start_time) * 1e9).astype(np.int64)
        return (offsets + self.origin_ns).tolist()

    def record(self) -> dict:
        return {"time_base": self.kind, "start_log_time_ns": str(self.origin_ns), "encoding": "protobuf"}


class McapLogger:
    """Observer writing every logged communication point of every instance to an MCAP file.

    Parameters
    ----------
    path : Path
        Output file (parent folders are created; an existing file is replaced: the caller
        decides whether that is wanted).
    layout : LogLayout
        The channels to write.
    time_base : TimeBase
        How simulated time maps to the messages' log times.
    coupling : dict or None
        The ``fuzzyslip.coupling`` record (the algebraic loops, :func:`~fuzzyslip.cosim.execution.coupling_record`).
    """

    def __init__(
        self,
        path: Path,
        layout: LogLayout,
        scenario,
        fmus: dict,
        time_base: TimeBase,
        argv=None,
        notes=(),
        variable_maps=None,
        coupling=None,
    ):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FuzzyslipError(f"{self.path}: cannot write the log ({folder_failure(exc)})") from None
        self._context = foxglove.Context()
        # compression on the logging thread: measured faster than the SDK's zstd worker threads here
        options = MCAPWriteOptions(
            compression=COMPRESSIONS[scenario.logging.compression],
            chunk_size=CHUNK_SIZE,
            profile=PROFILE,
            compression_threads=0,
        )
        try:
            self._sink = LogSink(self.path)
            self._writer = foxglove.open_mcap(self._sink, context=self._context, writer_options=options)
        except OSError as exc:
            raise FuzzyslipError(f"{self.path}: cannot write the log ({exc.strerror})") from None
        except Exception as exc:  # the SDK raises its own error types for I/O failures
            raise FuzzyslipError(f"{self.path}: cannot write the log ({exc})") from None
        self._time = time_base
        self._channels = channels = FoxgloveChannels(layout, self._context)
        self._encode, self._message, self._pose = channels.encode, channels.message, channels.pose
        self._t: float | None = None
        self._stamp = 0
        write = self._writer.write_metadata
        write(
            "fuzzyslip.scenario",
            {
                "name": scenario.name,
                "file": str(scenario.source),
                "description": scenario.description,
                "algorithm": scenario.algorithm,
                "start_time": repr(scenario.start_time),
                "stop_time": repr(scenario.stop_time),
                "step": repr(scenario.step),
                "order": json.dumps(list(scenario.order)),
                "roles": json.dumps(scenario.roles()),
                "report": json.dumps(scenario.report),
                "steps": json.dumps({name: scenario.instance_step(name) for name in scenario.order}),
                "text": _scenario_text(scenario),
                "start_values": json.dumps({name: dict(spec.start) for name, spec in scenario.instances.items()}),
                "overrides": json.dumps([list(o) for o in scenario.overrides]),
                "substituted": json.dumps(list(scenario.substituted)),
            },
        )
        write(LOG_RECORD, time_base.record())
        write("fuzzyslip.fmus", {name: json.dumps(info) for name, info in fmus.items()})
        if notes:
            write("fuzzyslip.substitution", {str(i): note for i, note in enumerate(notes)})
        if variable_maps:
            # the FMU's own names and units are logged; readers derive the scenario's (read_log)
            write(
                VARIABLE_MAP_RECORD,
                {
                    inst: json.dumps(
                        {
                            m.ours: {"variable": m.theirs, "factor": m.factor, "offset": m.offset, "unit": m.unit}
                            for m in maps.values()
                        }
                    )
                    for inst, maps in variable_maps.items()
                    if maps
                },
            )
        if coupling is not None:
            write(COUPLING_RECORD, coupling)
        write("fuzzyslip.versions", package_versions())
        write("fuzzyslip.command", {"argv": json.dumps(list(argv if argv is not None else sys.argv))})
        self.closed = False

    def observe(self, t: float, name: str, values, typed=None) -> None:
        """Log one instance's outputs at communication point ``t``: its Float64 buffer ``values``
        and its ``typed`` other outputs (:meth:`~fuzzyslip.cosim.signal_codec.SignalCodec.encode`)."""
        if t != self._t:
            self._t, self._stamp = t, self._time.stamp(t)
        self._message[name](self._encode[name](t, values, typed), self._stamp, None)
        pose = self._pose.get(name)
        if pose is not None:
            pose(t, self._stamp, values)
        if self._sink.error is not None:
            self._failed(t)

    def observe_block(self, block) -> None:
        """Log a block of points (:meth:`~fuzzyslip.cosim.interfaces.Observer.observe_block`): the
        messages :meth:`observe` would write, encoded a block at a time."""
        self._channels.write_block(block, self._time)
        self._t = None  # the next observe computes its stamp again
        if self._sink.error is not None:
            self._failed(max(times[-1] for _, _, times, _ in block))

    def flush(self) -> None:
        """Close the chunk in progress and push it to disk (the log is readable up to here)."""
        self._writer.flush()
        if self._sink.error is not None:
            self._failed(self._t)

    def _failed(self, t: float | None) -> None:
        """A write failed (:class:`~fuzzyslip.cosim.log_sink.LogSink`): the run stops here."""
        at = f" by t = {t:g} s" if t is not None else ""
        error = self._sink.error
        raise FuzzyslipError(
            f"{self.path}: writing the log failed{at} ({error.strerror if error else 'unknown'}); the run "
            "stopped, the log holds the steps written before (fuzzyslip metrics reads them)",
            category="incomplete",
        )

    def close(self, status: str, message: str = "", steps: int = 0, details: dict | None = None) -> None:
        """Record how the run ended (and ``details``, e.g. a paced run's overruns) and write the
        summary; safe to call once."""
        if self.closed:
            return
        self.closed = True
        record = {"status": status, "message": message, "steps": str(steps)}
        record.update({key: str(value) for key, value in (details or {}).items()})
        self._writer.write_metadata("fuzzyslip.result", record)
        self._writer.close()  # after a failed write, into the sink that drops it
        self._sink.close()


class _SubscriptionListener(ServerListener):
    """The live server's listener: sets ``subscribed`` when a client subscribes to any channel and
    keeps the time of the latest subscription (the other callbacks keep the SDK's defaults)."""

    def __init__(self):
        self.subscribed = threading.Event()
        self.last_subscription = 0.0

    def on_subscribe(self, client, channel) -> None:
        self.last_subscription = wallclock.monotonic()
        self.subscribed.set()


class LiveView:
    """Observer serving the log's channels over the Foxglove WebSocket protocol while the run goes.

    Every pose on the log's pose grid is sent (simulated time: a 3D panel moves smoothly and
    shows the poses the log has); the signal messages are throttled to at most ``rate`` steps
    per second of wall time (every instance's message of a step together), so a connected
    client costs the run a few hundred messages a second whatever the step. A message sent is
    the same bytes, at the same log time, as the file log's message of that point.
    """

    def __init__(self, layout: LogLayout, time_base: TimeBase, port: int, host: str = "127.0.0.1", rate: float = 30.0):
        self._context = foxglove.Context()
        self._listener = _SubscriptionListener()
        try:
            self.server = foxglove.start_server(
                name="fuzzyslip", host=host, port=port, context=self._context, server_listener=self._listener
            )
        except Exception as exc:  # the SDK reports a busy or forbidden port with its own error type
            raise FuzzyslipError(f"--live {port}: cannot serve the live view on {host}:{port} ({exc})") from None
        self.url = f"ws://{host}:{self.server.port}"
        channels = FoxgloveChannels(layout, self._context)
        self._encode, self._message, self._pose = channels.encode, channels.message, channels.pose
        self._time = time_base
        self._stamp = 0
        self._period = 1.0 / rate
        self._next = 0.0
        self._step_time: float | None = None
        self._sending = False

    def wait_for_subscriber(self, timeout: float) -> bool:
        """Block until a client has subscribed to a channel (True) or ``timeout`` seconds passed (False).

        A client that subscribes to several channels does so in one request, which the SDK
        reports one channel at a time: after the first, the run waits until no subscription
        has come for SUBSCRIPTIONS_SETTLE_S, so that every channel of the request sees t0.
        """
        if not self._listener.subscribed.wait(timeout):
            return False
        while (quiet := wallclock.monotonic() - self._listener.last_subscription) < SUBSCRIPTIONS_SETTLE_S:
            wallclock.sleep(SUBSCRIPTIONS_SETTLE_S - quiet)
        return True

    def observe(self, t: float, name: str, values, typed=None) -> None:
        if t != self._step_time:  # the first instance of a step decides for the whole step
            self._step_time, self._stamp = t, self._time.stamp(t)
            now = wallclock.perf_counter()
            self._sending = now >= self._next
            if self._sending:
                self._next = now + self._period
        if self._sending:
            self._message[name](self._encode[name](t, values, typed), self._stamp, None)
        pose = self._pose.get(name)
        if pose is not None:
            pose(t, self._stamp, values)

    def observe_block(self, block) -> None:
        """A block of points, each observed in turn (throttled as :meth:`observe` is)."""
        rows = {name: rows for name, _, _, rows in block}
        for t, name, i in block_rows(block):
            self.observe(t, name, rows[name][i])

    def flush(self) -> None:
        pass

    def close(self, status: str, message: str = "", steps: int = 0, details: dict | None = None) -> None:
        self.server.stop()


def _scenario_text(scenario) -> str:
    """The scenario file's text, or for an SSP archive its SystemStructure.ssd."""
    source = Path(scenario.source)
    try:
        if zipfile.is_zipfile(source):
            with zipfile.ZipFile(source) as archive:
                return archive.read("SystemStructure.ssd").decode("utf-8", "replace")
        return source.read_text(errors="replace")
    except (OSError, KeyError):
        return ""
