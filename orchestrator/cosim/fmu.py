"""One FMI 2.0 or 3.0 co-simulation instance: thin fmpy calls, every status checked.

fmpy raises on any status worse than warning; this layer turns that into a one-line
:class:`FuzzyslipError` naming the instance, the FMI function, the simulation time and the
FMU's own last log message. Value references are looked up by name from fmpy's model
description, once. The two versions differ here only where the standard does: FMI 3.0 has
no ``setupExperiment`` (start and stop time go to ``enterInitializationMode``), typed
accessors (``getFloat64``...), a ``doStep`` that may ask to end the simulation, and one log
callback per instance.
"""

from __future__ import annotations

import collections
import math
import os
import re
import zipfile
from ctypes import byref
from pathlib import Path, PurePosixPath

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave

from .archives import safe_extract
from .errors import FuzzyslipError, RunStopped, close_match_hint
from .exit_order import release_pythonfmu_in_order
from .fmu_info import load_model_description, unsupported_feature, value_kind, variable_shape
from .model_exchange import ModelExchangeOptions, ModelExchangeStepper
from .signal_codec import FMI3_INTEGERS, NUMPY_TYPES

STATUS_LABELS = ("ok", "warning", "discard", "error", "fatal", "pending")
# the Python type each accessor's values are given as
_CONVERT: dict = {
    **dict.fromkeys(("Real", "Float32", "Float64"), float),
    **dict.fromkeys(("Integer", *FMI3_INTEGERS), int),
    "Boolean": bool,
    "String": str,
    "Binary": bytes,
}
# the numpy type of each kind of value (value_kind) in arrays and logs; others are objects


def accessor_kind(variable, fmi3: bool) -> str:
    """The suffix of the get/set functions of ``variable``'s type: FMI 3.0 ``Float64`` ...
    (an Enumeration is an ``Int64``), FMI 2.0 ``Real``, ``Integer`` (also Enumerations),
    ``Boolean``, ``String``."""
    if variable.type == "Enumeration":
        return "Int64" if fmi3 else "Integer"
    return variable.type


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


class FmuInstance:
    """A loaded, extracted FMU with one instance named ``name``: co-simulation, or Model
    Exchange integrated by the engine (``interface = "me"``, :mod:`.model_exchange`).

    ``interface``: ``"cs"``, ``"me"`` or None (co-simulation where the FMU has it, else Model
    Exchange); ``solver``: the Model Exchange solver's options."""

    def __init__(
        self,
        name: str,
        path: Path,
        extract_root: Path,
        interface: str | None = None,
        solver: ModelExchangeOptions | None = None,
    ):
        self.name, self.path = name, Path(path)
        md = load_model_description(self.path)  # an FMI version other than 2.0 and 3.0 is refused there
        problem = unsupported_feature(md)
        if problem:
            raise FuzzyslipError(f"{self.path}: {problem}; instance '{name}' cannot run it")
        self.model_description = md
        self.fmi3 = md.fmiVersion == "3.0"
        offered = [kind for kind, part in (("cs", md.coSimulation), ("me", md.modelExchange)) if part is not None]
        chosen = interface or offered[0]
        if chosen not in offered:
            other = {"cs": "co-simulation", "me": "Model Exchange"}[chosen]
            raise FuzzyslipError(
                f"{self.path}: instance '{name}' asks for interface = '{chosen}', but the FMU has "
                f"no {other} interface (it offers {', '.join(offered)})"
            )
        self.model_exchange = chosen == "me"
        self.me_options = solver or ModelExchangeOptions()
        self.logs_states = self.model_exchange and self.me_options.log_states
        self.stepper: ModelExchangeStepper | None = None
        identifier = (md.modelExchange if self.model_exchange else md.coSimulation).modelIdentifier
        platform = fmpy.platform_tuple if self.fmi3 else fmpy.platform
        binary = PurePosixPath("binaries", platform, identifier + fmpy.sharedLibraryExtension)
        with zipfile.ZipFile(self.path) as archive:
            if str(binary) not in archive.namelist():
                platforms = sorted(
                    {
                        PurePosixPath(n).parts[1]
                        for n in archive.namelist()
                        if n.startswith("binaries/") and len(PurePosixPath(n).parts) > 2
                    }
                )
                raise FuzzyslipError(
                    f"{self.path}: no binary for this platform ({platform}); the FMU has "
                    f"{', '.join(platforms) or 'no binaries'}"
                )
        self.unzip_dir = safe_extract(self.path, Path(extract_root) / name)
        self.variables = {v.name: v for v in md.modelVariables}
        self.messages: collections.deque[tuple[int, str]] = collections.deque(maxlen=16)
        if self.model_exchange:
            slave = FMU3Model if self.fmi3 else FMU2Model
        else:
            slave = FMU3Slave if self.fmi3 else FMU2Slave
        token = md.instantiationToken if self.fmi3 else md.guid
        working_folder = os.getcwd()  # fmpy changes into the binary's folder to load it
        try:
            self.slave = slave(
                guid=token, unzipDirectory=str(self.unzip_dir), modelIdentifier=identifier, instanceName=name
            )
        except Exception as exc:  # fmpy loads every function of the interface up front (AttributeError,
            # OSError), and a library that does not load at all is fmpy's bare Exception
            raise FuzzyslipError(
                f"{self.path}: its binary {self._load_failure(exc, identifier)}, which its "
                f"{'Model Exchange' if self.model_exchange else 'co-simulation'} interface needs; "
                f"instance '{name}' cannot run it",
                category="fmu",
            ) from None
        finally:  # and does not change back when the library fails to load
            os.chdir(working_folder)
        release_pythonfmu_in_order(self.slave.dll)  # a known defect of pythonfmu's FMUs at exit
        self.instantiated = False
        self.initialized = False
        self.failed = False  # a call returned error or fatal
        self.fatal = False
        self._experiment: tuple[float, float | None] = (0.0, None)

    def _load_failure(self, exc: Exception, identifier: str) -> str:
        """What went wrong loading the binary, in words: the symbol it lacks, or the loader's reason."""
        missing = re.search(r"undefined symbol: (\w+)", str(exc))
        if missing:
            return f"lacks {missing.group(1)}"
        library = next(iter(sorted((Path(self.unzip_dir) / "binaries").glob(f"*/{identifier}.*"))), None)
        name = library.relative_to(self.unzip_dir).as_posix() if library is not None else identifier
        reason = str(exc).strip() or type(exc).__name__
        if library is not None:  # the loader's words, without the temporary folder's path
            for prefix in (f"Failed to load shared library {library}. ", f"{library}: ", str(library)):
                reason = reason.replace(prefix, "")
        return f"{name} does not load ({reason.strip().splitlines()[-1][:200]})"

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
            raise self.failure(self.function_name(function), label, time) from None

    def function_name(self, method: str) -> str:
        """The FMI function behind fmpy's method ``method`` (``doStep`` -> ``fmi3DoStep``)."""
        return f"fmi{3 if self.fmi3 else 2}{method[0].upper()}{method[1:]}"

    def raw_function(self, fmi2: str, fmi3: str):
        """The FMU's C function (fmpy has set its argument types) for the fast paths."""
        return self.slave._functions[fmi3 if self.fmi3 else fmi2]

    def failure(self, function: str, label: str, time: float | None) -> FuzzyslipError:
        """The error for ``function`` returning status ``label``; the instance remembers it: after
        an error only fmi2FreeInstance may follow (FMI 2.0 section 2.1.3; no fmi2Terminate), and
        after fatal not even that (pythonfmu would free its objects twice). A step answered with
        discard ends the run at its start (:class:`RunStopped`), the instance still terminated."""
        if label == "discard" and function.endswith("DoStep") and time is not None:
            return self.stopped(function, time)
        self.failed = True
        self.fatal = self.fatal or label == "fatal"
        when = f" at t = {time:g}" if time is not None else ""
        detail = self.last_message()
        return FuzzyslipError(
            f"instance '{self.name}' ({self.path.name}): {function} returned {label}{when}"
            + (f": {detail}" if detail else ""),
            category="fmu",
        )

    def instantiate(self) -> None:
        try:
            if self.fmi3:
                self.slave.instantiate(loggingOn=True, logMessage=self._log_message)
            else:
                _MESSAGES[self.name] = self.messages
                self.slave.instantiate(callbacks=_callbacks(), loggingOn=True)
        except Exception as exc:  # fmpy raises a bare Exception when instantiation returns NULL
            detail = self.last_message() or str(exc)
            kind = "ModelExchange" if self.model_exchange else "CoSimulation"
            function = f"fmi3Instantiate{kind}" if self.fmi3 else "fmi2Instantiate"
            raise FuzzyslipError(
                f"instance '{self.name}' ({self.path.name}): {function} failed: {detail}", category="fmu"
            ) from None
        self.instantiated = True

    def _log_message(self, environment, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        self.messages.append((int(status), readable_log_message(text)))

    def setup_experiment(self, start_time: float, stop_time: float | None) -> None:
        """FMI 2.0 ``setupExperiment``; FMI 3.0 keeps the times for ``enterInitializationMode``."""
        self._experiment = (start_time, stop_time)
        if not self.fmi3:
            self.call("setupExperiment", None, start_time, stop_time, time=start_time)

    def enter_initialization(self) -> None:
        start, stop = self._experiment
        if self.fmi3:
            self.call("enterInitializationMode", None, start, stop, time=start)
        else:
            self.call("enterInitializationMode", time=start)
        self.initialized = True

    def exit_initialization(self, component=None) -> int:
        """A Model Exchange instance's end of initialization: ``fmi2ExitInitializationMode``, the
        event iteration, continuous-time mode and its solver (the algorithms' call; 0: ok)."""
        start, stop = self._experiment
        self.call("exitInitializationMode", time=start)
        has_inputs = any(v.causality == "input" for v in self.model_description.modelVariables)
        self.stepper = ModelExchangeStepper(
            self, self.me_options, start, stop if stop is not None else start + 1.0, has_inputs
        )
        self.stepper.start(start)
        return 0

    def do_step(self, t: float, h: float) -> None:
        """One communication step; an FMI 3.0 FMU that asks to end the simulation stops the run."""
        if self.stepper is not None:
            self.stepper.step(t, h)
            return
        if not self.fmi3:
            self.call("doStep", t, h, time=t)
            return
        _, terminate, early, last = self.call("doStep", t, h, time=t)
        if terminate:
            raise self.termination_requested(t)

    def termination_requested(self, t: float) -> RunStopped:
        """The end of the run at ``t`` after an FMI 3.0 step from ``t`` set ``terminateSimulation``."""
        detail = self.last_message()
        # the others have not all stepped to t + h: t is the last point the whole system completed
        return RunStopped(
            f"instance '{self.name}' ({self.path.name}): fmi3DoStep asked to end the simulation "
            f"in the step from t = {t:g}; the run ends at t = {t:g}, the last completed point"
            + (f" ({detail})" if detail else ""),
            t,
        )

    def stopped(self, function: str, t: float) -> RunStopped:
        """The end of the run at ``t`` after a step from ``t`` answered discard: the FMU could not
        complete it, or (FMI 2.0's ``fmi2Terminated`` status) it asks to end the simulation."""
        detail = self.last_message()
        why = "cannot complete the step"
        if not self.fmi3:
            try:
                if self.slave.getBooleanStatus(2):  # fmi2Terminated
                    why = "asks to end the simulation"
            except Exception:  # an FMU that gives no status: a plain discard
                pass
        return RunStopped(
            f"instance '{self.name}' ({self.path.name}): {function} returned discard at t = {t:g}: "
            f"the FMU {why}; the run ends at t = {t:g}, the last completed point" + (f" ({detail})" if detail else ""),
            t,
        )

    # -- state --------------------------------------------------------------------------
    def get_state(self):
        """A copy of the FMU's state (``fmi2GetFMUstate`` / ``fmi3GetFMUState``)."""
        return self.call("getFMUState" if self.fmi3 else "getFMUstate")

    def set_state(self, state) -> None:
        self.call("setFMUState" if self.fmi3 else "setFMUstate", state)
        if self.stepper is not None:  # the solver's history belongs to the state left
            self.stepper.restart = True

    def free_state(self, state) -> None:
        self.call("freeFMUState" if self.fmi3 else "freeFMUstate", state)

    # -- variables ----------------------------------------------------------------------
    def variable(self, name: str, where: str = ""):
        """fmpy's ScalarVariable ``name``, or an error with the closest name."""
        if name not in self.variables:
            prefix = f"{where}: " if where else ""
            raise FuzzyslipError(
                f"{prefix}instance '{self.name}' ({self.path.name}) has no variable '{name}'"
                f"{close_match_hint(name, self.variables)}"
            )
        return self.variables[name]

    def set_value(self, name: str, value, time: float | None = None) -> None:
        """Set variable ``name`` (an array: from a nested list or array of its shape)."""
        v = self.variable(name)
        if self.stepper is not None:  # a value set between points: a discontinuity for the solver
            self.stepper.restart = True
        values = np.asarray(value, dtype=object).ravel().tolist() if variable_shape(v) else [value]
        kind = accessor_kind(v, self.fmi3)
        convert = _CONVERT[kind]
        self.call(f"set{kind}", [v.valueReference], [convert(x) for x in values], time=time)

    def get_values(self, kind: str, vrs: list, count: int, time: float | None = None) -> list:
        """The values of the variables ``vrs`` of accessor ``kind`` (:func:`accessor_kind`), ``count``
        in all (arrays flat, row-major), as Python values: strings decoded, booleans as bool."""
        if self.fmi3:
            values = self.call(f"get{kind}", vrs, count, time=time)  # fmpy decodes FMI 3.0 strings itself
        else:
            values = self.call(f"get{kind}", vrs, time=time)
            if kind == "String":
                values = [x.decode("utf-8") for x in values]
        return [bool(x) for x in values] if kind == "Boolean" else list(values)

    def get_value(self, name: str, time: float | None = None):
        """Variable ``name``'s value; an array's as a numpy array of its shape."""
        v = self.variable(name)
        shape = variable_shape(v)
        values = self.get_values(accessor_kind(v, self.fmi3), [v.valueReference], math.prod(shape), time)
        if not shape:
            return values[0]
        return np.array(values, dtype=NUMPY_TYPES.get(value_kind(v), object)).reshape(shape)

    # -- teardown -----------------------------------------------------------------------
    def close(self) -> None:
        """Terminate (if initialized and no call failed) and free the instance; never raises.

        An instance that returned fmi2Fatal is left alone, as the standard requires.
        """
        if self.instantiated and not self.fatal:
            if self.initialized and not self.failed:
                try:
                    self.slave.terminate()
                except Exception:  # a failed FMU may refuse to terminate; freeing must still happen
                    pass
            try:
                self.slave.freeInstance()
            except Exception:
                pass
            self.instantiated = self.initialized = False
