"""Inputs crafted for the refusal tests (tests/test_refusals*.py): archives, scenario tables, SSP
archives and logs edited one place at a time, and the check that a call is refused in one line."""

from __future__ import annotations

import copy
import html
import json
import zipfile
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from fuzzyslip.cosim.errors import FuzzyslipError


def refused(call, *fragments, prefix: str = ""):
    """``call()`` raises a FuzzyslipError whose one line starts with ``prefix`` and holds every
    fragment; returns the message."""
    with pytest.raises(FuzzyslipError) as error:
        call()
    message = str(error.value)
    assert "\n" not in message and message.startswith(prefix), message
    for fragment in fragments:
        assert fragment in message, message
    return message


def zip_of(path: Path, members: dict, symlinks=()) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        for name in symlinks:
            info = zipfile.ZipInfo(name)
            info.external_attr = 0o120777 << 16  # a symbolic link's mode
            archive.writestr(info, "/etc/passwd")
    return path


SCENARIO = {
    "name": "s",
    "run": {"stop_time": 1.0, "step": 0.01},
    "instances": {"a": {"fmu": "A.fmu"}, "b": {"fmu": "B.fmu"}},
    "connections": ["a.y -> b.u"],
}


def block_paths(folder: Path) -> dict:
    """Instance -> FMU file of the two algebraic blocks the ``blocks_ssp`` fixture builds in ``folder``."""
    return {"a": folder / "BlockA.fmu", "b": folder / "BlockB.fmu"}


def on_blocks(folder: Path, a=None, b=None, **top) -> dict:
    """SCENARIO's table on those two blocks: ``a`` and ``b`` the extra keys of each instance,
    ``top`` top-level keys."""
    paths = block_paths(folder)
    instances = {"a": {"fmu": str(paths["a"]), **(a or {})}, "b": {"fmu": str(paths["b"]), **(b or {})}}
    return copy.deepcopy(SCENARIO) | {"instances": instances} | top


def edited(**changes):
    """A copy of SCENARIO: ``key=value`` replaces a top-level key, ``a__key=value`` a key of
    instance a."""
    data = copy.deepcopy(SCENARIO)
    for key, value in changes.items():
        if "__" in key:
            instance, field = key.split("__")
            data["instances"][instance][field] = value
        else:
            data[key] = value
    return data


SOURCE = Path("/scenarios/s.toml")


def rewritten(archive: Path, out: Path, ssd=None, annotation=None, members=None) -> Path:
    """``archive`` copied to ``out`` with SystemStructure.ssd's text passed through ``ssd``, the
    fuzzyslip annotation's JSON (a dict) through ``annotation``, other members replaced."""
    members = dict(members or {})
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            data = members.pop(info.filename, source.read(info))
            if info.filename == "SystemStructure.ssd":
                text = data.decode()
                if annotation is not None:
                    start = text.index("json=") + 6
                    end = text.index('"', start)
                    extra = json.loads(html.unescape(text[start:end]))
                    text = text[:start] + html.escape(annotation(extra), quote=True) + text[end:]
                data = (ssd(text) if ssd else text).encode()
            if data is not None:
                target.writestr(info.filename, data)
        for name, data in members.items():
            target.writestr(name, data)
    return out


def with_keys(**changes):
    return lambda extra: json.dumps(extra | changes)


def remade(log: Path, out: Path, metadata=None, channel_metadata=None, messages=True) -> Path:
    """``log`` written again to ``out`` by the mcap library: each metadata record through
    ``metadata(name, dict)`` (None drops it), each channel's metadata through
    ``channel_metadata(topic, dict)``, the messages kept, dropped, or those of the log times
    ``messages`` (a set) kept."""
    with open(log, "rb") as stream, open(out, "wb") as sink:
        reader = make_reader(stream)
        summary = reader.get_summary()
        writer = Writer(sink)
        writer.start()
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channels = {
            cid: writer.register_channel(
                c.topic,
                c.message_encoding,
                schemas.get(c.schema_id, 0),
                channel_metadata(c.topic, dict(c.metadata)) if channel_metadata else dict(c.metadata),
            )
            for cid, c in summary.channels.items()
        }
        for record in reader.iter_metadata():
            kept = metadata(record.name, dict(record.metadata)) if metadata else dict(record.metadata)
            if kept is not None:
                writer.add_metadata(record.name, kept)
        for _, channel, message in reader.iter_messages() if messages else ():
            if messages is True or message.log_time in messages:
                writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()
    return out


def without_scenario(name, record):
    return None if name == "fuzzyslip.scenario" else record


def with_roles(roles):
    return lambda name, record: record | {"roles": json.dumps(roles)} if name == "fuzzyslip.scenario" else record


def fmu_with_model_description(source: Path, out: Path, edit) -> Path:
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            dst.writestr(info, edit(data.decode()).encode() if info.filename == "modelDescription.xml" else data)
    return out
