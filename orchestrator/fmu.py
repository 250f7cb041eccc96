"""One FMU 2.0 co-simulation instance: thin fmpy calls, every status checked.

fmpy raises on any status worse than warning; this layer turns that into a one-line
:class:`FuzzyslipError` naming the instance, the FMI function, the simulation time and the
FMU's own last log message. Value references are looked up by name from fmpy's model
description, once.
"""
from __future__ import annotations

import collections
import os
import re
import zipfile
from ctypes import byref
from pathlib import Path, PurePosixPath

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from .errors import FuzzyslipError, close_match_hint
from .fmu_info import load_model_description

STATUS_LABELS = ("ok", "warning", "discard", "error", "fatal", "pending")
# pythonfmu reports a Python exception as "Fatal py exception encountered: [where] ...\nValueError('...')"
_PYTHONFMU_EXCEPTION = re.compile(r"Fatal py exception encountered: \[(\w+)\][^\n]*\n(\w+)\((['\"])(.*)\3\)\s*$", re.S)
_PYTHONFMU_BARE = re.compile(r"Fatal py exception encountered: \[(\w+)\][^\n]*\s(['\"])(.*)\2\s*$", re.S)


def readable_log_message(text: str) -> str:
    """One line; a pythonfmu exception report shortened to ``Type: message`` (or the message)."""
    text = text.strip()
    match = _PYTHONFMU_EXCEPTION.search(text)
    if match:
        text = f"{match.group(2)}: {match.group(4)}"
    else:
        bare = _PYTHONFMU_BARE.search(text)
        if bare:
            text = f"Python exception in {bare.group(1)}: {bare.group(3)}"
    return " ".join(text.split())


# fmpy's native proxy that formats printf-style messages keeps a single Python logger, so
# all instances share one callback structure that files each message under the name of
# the instance that sent it.
_MESSAGES: dict = {}
_CALLBACKS = None


def _log(env, instance_name, status, category, message):
    name = instance_name.decode("utf-8", "replace") if isinstance(instance_name, bytes) else str(instance_name)
    text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
    queue = _MESSAGES.get(name)
    if queue is not None:
        queue.append((int(status), readable_log_message(text)))


def _logger_proxy():
    """fmpy's native printf-formatting logger proxy, or None where its library is missing."""
    try:
        from fmpy.logging import addLoggerProxy
    except (ImportError, OSError, AttributeError):
        return None
    return addLoggerProxy


def _callbacks() -> fmi2CallbackFunctions:
    global _CALLBACKS
    if _CALLBACKS is None:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        proxy = _logger_proxy()
        if proxy is not None:  # without it, messages with printf arguments arrive unformatted
            proxy(byref(callbacks))
        _CALLBACKS = callbacks
    return _CALLBACKS


def safe_extract(fmu: Path, target: Path) -> Path:
    """Extract ``fmu`` into ``target``, refusing members that would land outside it."""
    target.mkdir(parents=True, exist_ok=True)
    root = target.resolve()
    with zipfile.ZipFile(fmu) as archive:
        for member in archive.infolist():
            name = PurePosixPath(member.filename)
            destination = (root / name).resolve()
            if name.is_absolute() or ".." in name.parts or os.path.commonpath([root, destination]) != str(root):
                raise FuzzyslipError(f"{fmu}: refused to extract '{member.filename}', which points outside "
                                     f"the extraction folder (unsafe archive)")
        archive.extractall(root)
    return root


class FmuInstance:
    """A loaded, extracted FMU with one co-simulation instance named ``name``."""

    def __init__(self, name: str, path: Path, extract_root: Path):
        self.name, self.path = name, Path(path)
        md = load_model_description(self.path)
        if md.fmiVersion != "2.0":
            raise FuzzyslipError(f"{self.path}: FMI version {md.fmiVersion}; instance '{name}' needs an FMI 2.0 FMU")
        if md.coSimulation is None:
            raise FuzzyslipError(f"{self.path}: model exchange only; instance '{name}' needs a co-simulation FMU")
        self.model_description = md
        identifier = md.coSimulation.modelIdentifier
        binary = PurePosixPath("binaries", fmpy.platform, identifier + fmpy.sharedLibraryExtension)
        with zipfile.ZipFile(self.path) as archive:
            if str(binary) not in archive.namelist():
                platforms = sorted({PurePosixPath(n).parts[1] for n in archive.namelist()
                                    if n.startswith("binaries/") and len(PurePosixPath(n).parts) > 2})
                raise FuzzyslipError(f"{self.path}: no binary for this platform ({fmpy.platform}); the FMU has "
                                     f"{', '.join(platforms) or 'no binaries'}")
        self.unzip_dir = safe_extract(self.path, Path(extract_root) / name)
        self.variables = {v.name: v for v in md.modelVariables}
        self.messages = collections.deque(maxlen=16)
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=str(self.unzip_dir), modelIdentifier=identifier,
                               instanceName=name)
        self.instantiated = False
        self.initialized = False
        self.fatal = False


    def last_message(self) -> str:
        """The most severe recent log message of the FMU, or ``""``."""
        if not self.messages:
            return ""
        status, text = max(self.messages, key=lambda m: m[0])
        return text

    # -- calls --------------------------------------------------------------------------
    def call(self, function: str, *args, time: float | None = None):
        """Call ``self.slave.<function>(*args)``; a failing status becomes a FuzzyslipError."""
        try:
            return getattr(self.slave, function)(*args)
        except FMICallException as exc:
            label = STATUS_LABELS[exc.status] if 0 <= exc.status < len(STATUS_LABELS) else str(exc.status)
            if label == "fatal":
                # FMI 2.0 (2.1.3): after fmi2Fatal no function of the FMU may be called,
                # fmi2FreeInstance included (pythonfmu would free its objects twice).
                self.fatal = True
            raise self.failure(f"fmi2{function[0].upper()}{function[1:]}", label, time) from None

    def failure(self, function: str, label: str, time: float | None) -> FuzzyslipError:
        when = f" at t = {time:g}" if time is not None else ""
        detail = self.last_message()
        return FuzzyslipError(f"instance '{self.name}' ({self.path.name}): {function} returned {label}{when}"
                              + (f": {detail}" if detail else ""))

    def instantiate(self) -> None:
        _MESSAGES[self.name] = self.messages
        try:
            self.slave.instantiate(callbacks=_callbacks(), loggingOn=True)
        except Exception as exc:  # fmpy raises a bare Exception when fmi2Instantiate returns NULL
            detail = self.last_message() or str(exc)
            raise FuzzyslipError(f"instance '{self.name}' ({self.path.name}): fmi2Instantiate failed: {detail}") from None
        self.instantiated = True

    # -- variables ----------------------------------------------------------------------
    def variable(self, name: str, where: str = ""):
        """fmpy's ScalarVariable ``name``, or an error with the closest name."""
        if name not in self.variables:
            prefix = f"{where}: " if where else ""
            raise FuzzyslipError(f"{prefix}instance '{self.name}' ({self.path.name}) has no variable '{name}'"
                                 f"{close_match_hint(name, self.variables)}")
        return self.variables[name]

    def set_value(self, name: str, value, time: float | None = None) -> None:
        v = self.variable(name)
        vr = [v.valueReference]
        if v.type == "Real":
            self.call("setReal", vr, [float(value)], time=time)
        elif v.type in ("Integer", "Enumeration"):
            self.call("setInteger", vr, [int(value)], time=time)
        elif v.type == "Boolean":
            self.call("setBoolean", vr, [bool(value)], time=time)
        else:
            self.call("setString", vr, [str(value)], time=time)

    def get_value(self, name: str, time: float | None = None):
        v = self.variable(name)
        vr = [v.valueReference]
        if v.type == "Real":
            return self.call("getReal", vr, time=time)[0]
        if v.type in ("Integer", "Enumeration"):
            return self.call("getInteger", vr, time=time)[0]
        if v.type == "Boolean":
            return bool(self.call("getBoolean", vr, time=time)[0])
        return self.call("getString", vr, time=time)[0].decode("utf-8")

    # -- teardown -----------------------------------------------------------------------
    def close(self) -> None:
        """Terminate (if initialized) and free the instance; never raises.

        An instance that returned fmi2Fatal is left alone, as the standard requires.
        """
        if self.instantiated and not self.fatal:
            if self.initialized:
                try:
                    self.slave.terminate()
                except Exception:  # a failed FMU may refuse to terminate; freeing must still happen
                    pass
            try:
                self.slave.freeInstance()
            except Exception:
                pass
            self.instantiated = self.initialized = False
