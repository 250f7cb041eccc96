"""Read FMU model descriptions through fmpy, with one-line errors for bad files."""

from __future__ import annotations

import functools
from pathlib import Path

from fmpy import read_model_description

from .archives import checked_xml, open_archive
from .errors import FuzzyslipError

FMI_VERSIONS = ("2.0", "3.0")
# FMI 2.0 and 3.0 names of the same kind of value: connections between them are allowed
_SAME_KIND = {"Real": "Float64", "Integer": "Int32"}


def value_kind(variable) -> str:
    """The variable's type with FMI 2.0 names in FMI 3.0 terms (``Real`` -> ``Float64``)."""
    return _SAME_KIND.get(variable.type, variable.type)


def is_float64(variable) -> bool:
    """A 64-bit floating-point scalar (FMI 2.0 Real, FMI 3.0 Float64 without dimensions): the
    fast path's kind."""
    return value_kind(variable) == "Float64" and not variable.dimensions


def is_real(variable) -> bool:
    """A floating-point variable of either version and either precision."""
    return variable.type in ("Real", "Float64", "Float32")


def unsupported_feature(md) -> str | None:
    """What in an FMU's model description this engine does not run, in words, or None."""
    if md.coSimulation is None and md.modelExchange is None:
        return (
            "scheduled execution only (not supported)"
            if getattr(md, "scheduledExecution", None)
            else "neither co-simulation nor Model Exchange"
        )
    for v in md.modelVariables:
        if v.type == "Clock" or v.clocks:
            return f"variable '{v.name}' is or depends on a clock (FMI 3.0 clocks are not supported)"
    return None


def variable_shape(variable) -> tuple:
    """The dimensions of an FMI 3.0 array variable (empty for a scalar): each ``<Dimension>``'s
    ``start``, or the start value of the structural parameter it names."""
    shape = []
    for dimension in variable.dimensions or ():
        size = dimension.start if dimension.variable is None else dimension.variable.start
        shape.append(int(size))
    return tuple(shape)


def variable_unit(variable) -> str | None:
    """The unit of an fmpy ScalarVariable: its own, else its declared type's, else None."""
    return variable.unit or (variable.declaredType.unit if variable.declaredType is not None else None)


def runs_python(md) -> bool:
    """Whether the FMU runs Python code in the importing process's interpreter: the FMUs that
    pythonfmu and pythonfmu3 export (their ``generationTool``), whose every FMI call takes the
    interpreter lock. (An FMU that embeds Python otherwise cannot be told from its files.)"""
    return (md.generationTool or "").lower().startswith("pythonfmu")


def load_model_description(path: Path | str):
    """fmpy's ModelDescription of ``path``, or a :class:`FuzzyslipError` saying what is wrong.

    Parsed once per file version (path, size, modification time) in a process: a study's runs
    and a run's checks read the same FMUs again and again. The object is shared: read it only.
    """
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        stat = None
    if stat is None or not path.is_file():
        return _parse_model_description(path)  # the errors say what is wrong
    return _cached_model_description(path.resolve(), stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=256)
def _cached_model_description(path: Path, size: int, mtime_ns: int):
    return _parse_model_description(path)


def _parse_model_description(path: Path):
    with open_archive(path, "modelDescription.xml", "FMU") as archive:
        # fmpy's parser resolves entities and DTDs: the document is read without them first
        version = checked_xml(archive, path, "modelDescription.xml").get("fmiVersion")
    if version is not None and version not in FMI_VERSIONS:
        raise FuzzyslipError(f"{path}: FMI version {version}; fuzzyslip runs FMI 2.0 and 3.0 co-simulation FMUs")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises bare Exceptions and lxml errors for broken XML
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise FuzzyslipError(f"{path}: broken modelDescription.xml ({message})") from None


def describe_fmu(path: Path | str) -> str:
    """A table of the FMU's variables: name, causality, variability, type, unit, start, description."""
    md = load_model_description(path)
    kinds = []
    if md.coSimulation is not None:
        kinds.append("co-simulation")
    if md.modelExchange is not None:
        kinds.append("model exchange")
    lines = [f"{md.modelName} (FMI {md.fmiVersion}, {', '.join(kinds) or 'no interface'}, guid {md.guid})"]
    if md.description:
        lines.append(md.description)
    rows = [("name", "causality", "variability", "type", "unit", "start", "description")]
    for v in md.modelVariables:
        shape = variable_shape(v)
        rows.append(
            (
                v.name,
                v.causality or "",
                v.variability or "",
                v.type + (f"[{','.join(map(str, shape))}]" if shape else ""),
                v.unit or "",
                "" if v.start is None else str(v.start),
                v.description or "",
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(6)]
    for r in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(r[:6], widths)) + "  " + r[6])
    return "\n".join(lines)


def distinct_variables(md) -> list:
    """The model's variables, each once: without FMI 3.0 ``<Alias>`` entries (fmpy lists them as
    variables of their own) and, in FMI 2.0, one variable of each type and value reference
    (FMI 2.0's aliases): the first output among them, else the first."""
    chosen: dict = {}
    for v in md.modelVariables:
        if getattr(v, "alias", None) is not None:
            continue
        key = (v.type, v.valueReference)
        if key not in chosen or (v.causality == "output" and chosen[key].causality != "output"):
            chosen[key] = v
    kept = {id(v) for v in chosen.values()}
    return [v for v in md.modelVariables if id(v) in kept]


def alias_names(md, variable) -> tuple:
    """The other names of ``variable``: its FMI 3.0 ``<Alias>`` names, or the FMI 2.0 variables
    of the same type and value reference."""
    return tuple(
        v.name
        for v in md.modelVariables
        if v is not variable and v.type == variable.type and v.valueReference == variable.valueReference
    )
