"""MCAP logging (a read-only observer) and reading a log back.

One channel per instance (``/<instance>``, JSON messages with a JSON Schema, one message
per logged communication point, every Real output), plus ``/<instance>/pose`` as
``foxglove.PoseInFrame`` for the plant and the trajectory so Foxglove's 3D panel shows the
robot and its reference. Written as the run proceeds in zstd chunks; ``flush()`` closes
the chunk in progress so the file on disk holds every message up to that point.
Metadata records the scenario, the FMUs, package versions, the command line and, at the
end, how the run finished.
"""
from __future__ import annotations

import json
import math
import platform
import sys
import zipfile
from dataclasses import dataclass
from importlib import metadata as pkg_metadata
from pathlib import Path

import numpy as np
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .errors import FuzzyslipError

PROFILE = "fuzzyslip"
CHUNK_SIZE = 512 * 1024
POSE_SCHEMA = {
    "title": "foxglove.PoseInFrame",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "frame_id": {"type": "string"},
        "pose": {"type": "object", "properties": {
            "position": {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}},
            "orientation": {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}}},
    },
}
_POSE_TEMPLATE = ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":"world","pose":{"position":{"x":%.17g,'
                  '"y":%.17g,"z":0.0},"orientation":{"x":0.0,"y":0.0,"z":%.17g,"w":%.17g}}}')
POSE_SOURCES = {"plant": ("x", "y", "phi"), "trajectory": ("x_d", "y_d", "phi_d")}


def package_versions() -> dict:
    versions = {"python": platform.python_version()}
    for name in ("fuzzyslip", "fmpy", "pythonfmu", "mcap", "numpy", "scipy"):
        try:
            versions[name] = pkg_metadata.version(name)
        except pkg_metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _time_ns(t: float) -> int:
    return int(round(t * 1e9))


PLANT_MAP_RECORD = "fuzzyslip.plant_map"


class McapLogger:
    """Observer writing every logged communication point of every instance.

    Parameters
    ----------
    path : Path
        Output file (parent folders are created).
    channels : dict
        Instance name -> list of logged Real output names, in buffer order.
    roles : dict
        Role ("plant", "trajectory") -> instance name, for the pose channels and metrics.
    """

    def __init__(self, path: Path, channels: dict, roles: dict, scenario, fmus: dict, argv=None, notes=(),
                 plant_map=None):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise FuzzyslipError(f"{self.path}: cannot write the log ({exc.strerror})") from None
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=f"fuzzyslip {package_versions()['fuzzyslip']}")
        self._sequence = 0
        self._channels = {}
        for name, outputs in channels.items():
            schema = {"title": f"fuzzyslip.{name}", "type": "object",
                      "properties": {"t": {"type": "number", "description": "simulation time [s]"},
                                     **{o: {"type": "number"} for o in outputs}}}
            schema_id = self._writer.register_schema(f"fuzzyslip.{name}", "jsonschema",
                                                     json.dumps(schema).encode())
            channel_id = self._writer.register_channel(f"/{name}", "json", schema_id)
            # A prebuilt format keeps encoding cheap; 17 significant digits round-trip every
            # double exactly and format a third faster than repr.
            template = "{" + ",".join(['"t":%.17g'] + [f'"{o}":%.17g' for o in outputs]) + "}"
            self._channels[name] = (channel_id, template)
        pose_schema = self._writer.register_schema("foxglove.PoseInFrame", "jsonschema",
                                                   json.dumps(POSE_SCHEMA).encode())
        self._poses = {}
        for role, inst in roles.items():
            if role in POSE_SOURCES and inst in channels and all(v in channels[inst] for v in POSE_SOURCES[role]):
                idx = [channels[inst].index(v) for v in POSE_SOURCES[role]]
                self._poses[inst] = (self._writer.register_channel(f"/{inst}/pose", "json", pose_schema), idx)
        self._writer.add_metadata("fuzzyslip.scenario", {
            "name": scenario.name, "file": str(scenario.source), "description": scenario.description,
            "algorithm": scenario.algorithm, "start_time": repr(scenario.start_time),
            "stop_time": repr(scenario.stop_time), "step": repr(scenario.step),
            "order": json.dumps(list(scenario.order)), "roles": json.dumps(roles),
            "paper_case": "" if scenario.paper_case is None else str(scenario.paper_case),
            "text": _scenario_text(scenario),
            "start_values": json.dumps({name: dict(spec.start) for name, spec in scenario.instances.items()})})
        self._writer.add_metadata("fuzzyslip.fmus", {name: json.dumps(info) for name, info in fmus.items()})
        if notes:
            self._writer.add_metadata("fuzzyslip.substitution", {str(i): note for i, note in enumerate(notes)})
        if plant_map:
            # the plant's own names and units are logged; readers derive the contract's (read_log)
            self._writer.add_metadata(PLANT_MAP_RECORD, {
                m.ours: json.dumps({"variable": m.theirs, "factor": m.factor, "offset": m.offset})
                for m in plant_map.values()})
        self._writer.add_metadata("fuzzyslip.versions", package_versions())
        self._writer.add_metadata("fuzzyslip.command", {"argv": json.dumps(list(argv if argv is not None
                                                                                  else sys.argv))})
        self.messages = 0
        self.closed = False

    def observe(self, t: float, name: str, values) -> None:
        """Log one instance's outputs at communication point ``t``."""
        channel_id, template = self._channels[name]
        stamp = _time_ns(t)
        self._writer.add_message(channel_id, stamp, (template % (t, *values[:])).encode(), stamp, self._sequence)
        self._sequence += 1
        pose = self._poses.get(name)
        if pose is not None:
            x, y, phi = (values[i] for i in pose[1])
            text = _POSE_TEMPLATE % (stamp // 1_000_000_000, stamp % 1_000_000_000, x, y,
                                     math.sin(phi / 2), math.cos(phi / 2))
            self._writer.add_message(pose[0], stamp, text.encode(), stamp, self._sequence)
            self._sequence += 1
        self.messages += 1

    def flush(self) -> None:
        """Close the chunk in progress and push it to disk (the log is readable up to here)."""
        self._writer.flush()

    def close(self, status: str, message: str = "", steps: int = 0) -> None:
        """Record how the run ended and write the summary; safe to call once."""
        if self.closed:
            return
        self.closed = True
        self._writer.add_metadata("fuzzyslip.result", {"status": status, "message": message, "steps": str(steps)})
        self._writer.finish()
        self._file.close()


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


@dataclass
class LogData:
    """A log read back: per instance, times and signals; the metadata records.

    ``complete`` is False when the file ends early (a run killed before it could finish
    the log): everything up to the last chunk written is still returned.
    """

    metadata: dict
    times: dict          # instance -> np.ndarray
    signals: dict        # "instance.variable" -> np.ndarray
    complete: bool = True


def _records(path: Path):
    """Every record of an MCAP file in order, and whether the file ended cleanly.

    Streams the file (no summary needed), so a log truncated by a crash reads up to its
    last complete record.
    """
    records = []
    complete = True
    with open(path, "rb") as handle:
        try:
            for record in StreamReader(handle, skip_magic=False).records:
                records.append(record)
        except Exception as exc:  # a truncated tail ends the stream with a decoding error
            if not records:
                raise FuzzyslipError(f"{path}: not a readable MCAP log ({type(exc).__name__}: {exc})") from None
            complete = False
    if not any(isinstance(r, Footer) for r in records):
        complete = False
    return records, complete


def read_log(path: Path | str, instances=None) -> LogData:
    """Read an MCAP log written by :class:`McapLogger`.

    ``instances``: the instances whose messages to decode (default all), or a callable
    choosing them from the metadata, which the logger writes before any message.
    """
    path = Path(path)
    if not path.exists():
        raise FuzzyslipError(f"{path}: log file not found")
    records, complete = _records(path)
    meta, schemas, channels = {}, {}, {}
    columns: dict = {}
    times: dict = {}
    wanted = None if instances is None or callable(instances) else set(instances)
    for record in records:
        if isinstance(record, Metadata):
            meta[record.name] = dict(record.metadata)
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            if callable(instances) and wanted is None:
                wanted = set(instances(meta))
            channel = channels[record.channel_id]
            if not schemas[channel.schema_id].name.startswith("fuzzyslip."):
                continue
            name = channel.topic[1:]
            if wanted is not None and name not in wanted:
                continue
            values = json.loads(record.data)
            times.setdefault(name, []).append(values.pop("t"))
            table = columns.setdefault(name, {})
            for key, value in values.items():
                table.setdefault(key, []).append(value)
    if "fuzzyslip.scenario" not in meta:
        raise FuzzyslipError(f"{path}: not a fuzzyslip log (no fuzzyslip.scenario metadata)")
    signals = {f"{name}.{key}": np.asarray(values, dtype=float)
               for name, table in columns.items() for key, values in table.items()}
    _add_contract_signals(meta, signals)
    return LogData(meta, {k: np.asarray(v, dtype=float) for k, v in times.items()}, signals, complete)


def _add_contract_signals(meta: dict, signals: dict) -> None:
    """A plant logged through a plant map: its outputs also under the contract's names and units."""
    plant = json.loads(meta.get("fuzzyslip.scenario", {}).get("roles", "{}")).get("plant")
    for ours, text in meta.get(PLANT_MAP_RECORD, {}).items():
        mapped = json.loads(text)
        theirs = signals.get(f"{plant}.{mapped['variable']}")
        if theirs is not None and f"{plant}.{ours}" not in signals:
            signals[f"{plant}.{ours}"] = mapped["factor"] * theirs + mapped["offset"]


def indices_from_log(path: Path | str) -> dict:
    """The quality indices computed from the log alone (same shape as ``run --json``)."""
    return indices_and_metadata(path)[0]


def indices_and_metadata(path: Path | str) -> tuple[dict, dict]:
    """The quality indices and the metadata records of a log, from one read of the file."""
    from .metrics import indices_from_signals

    def metric_instances(meta):
        roles = json.loads(meta["fuzzyslip.scenario"]["roles"])
        return [roles[role] for role in ("plant", "trajectory") if role in roles]

    data = read_log(path, metric_instances)
    scenario = data.metadata["fuzzyslip.scenario"]
    roles = json.loads(scenario["roles"])
    if "plant" not in roles or "trajectory" not in roles:
        raise FuzzyslipError(f"{path}: the logged system has no plant and trajectory roles; no quality indices")
    plant, trajectory = roles["plant"], roles["trajectory"]
    if plant not in data.times or trajectory not in data.times:
        raise FuzzyslipError(f"{path}: the log holds no messages of '{plant}' or '{trajectory}'")
    n = min(len(data.times[plant]), len(data.times[trajectory]))
    reference = {k: data.signals[f"{trajectory}.{k}"][:n] for k in ("x_d", "y_d", "phi_d")}
    pose = {k: data.signals[f"{plant}.{k}"][:n] for k in ("x", "y", "phi")}
    indices = indices_from_signals(data.times[plant][:n], reference, pose, float(scenario["start_time"]))
    return indices, data.metadata


def read_log_metadata(path: Path | str) -> dict:
    path = Path(path)
    if not path.exists():
        raise FuzzyslipError(f"{path}: log file not found")
    records, _ = _records(path)
    return {r.name: dict(r.metadata) for r in records if isinstance(r, Metadata)}
