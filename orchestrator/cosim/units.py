"""Unit symbols to SI: FMI 2.0 BaseUnit exponents, factor and offset.

Unit symbols follow the FMI convention ``N.m``, ``m/s2``, ``kg.m2``: factors joined by
``.`` and ``/`` with an optional integer exponent. Our own names are a table (build.UNITS);
anything else (``mm``, ``deg``, ``km/h``, ``N.cm``, ``degC``) is resolved with pint, except
angles, which FMI counts as a base unit (``rad``) and pint as dimensionless.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import cache

# SI base-unit exponents of the unit symbols our FMUs use, read without pint
UNITS = {
    "1": {},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg.m2": {"kg": 1, "m": 2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "rad/m": {"rad": 1, "m": -1},
    "rad/m2": {"rad": 1, "m": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m.s/m": {"kg": 1, "m": 1, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
# pint dimension -> FMI BaseUnit attribute
_DIMENSIONS = {
    "[mass]": "kg",
    "[length]": "m",
    "[time]": "s",
    "[current]": "A",
    "[temperature]": "K",
    "[substance]": "mol",
    "[luminosity]": "cd",
}
# angle units pint treats as dimensionless: factor to rad
_ANGLES = {
    "rad": 1.0,
    "deg": math.pi / 180.0,
    "degree": math.pi / 180.0,
    "rev": 2.0 * math.pi,
    "turn": 2.0 * math.pi,
    "mrad": 1e-3,
}
_FACTOR = re.compile(r"^([A-Za-z_\u00b5\u03bc]+)(-?\d+)?$")


class UnitError(ValueError):
    """A unit symbol that cannot be resolved to SI."""


@dataclass(frozen=True)
class SiUnit:
    """``value_SI = factor * value + offset``, in the SI unit with these base exponents."""

    exponents: tuple  # ((base, exponent), ...) without zero exponents, in BASE_UNITS order
    factor: float = 1.0
    offset: float = 0.0

    def same_dimension(self, other: SiUnit) -> bool:
        return self.exponents == other.exponents


def _exponents(mapping: dict) -> tuple:
    return tuple((base, int(mapping[base])) for base in BASE_UNITS if mapping.get(base))


@cache
def _registry():
    import pint

    return pint.UnitRegistry()


def _pint_factor(symbol: str) -> tuple[dict, float, float]:
    registry = _registry()
    try:
        unit = registry.Unit(symbol)
    except Exception:  # pint raises several types (UndefinedUnitError, AttributeError, ...)
        raise UnitError(f"unknown unit '{symbol}'") from None
    zero = registry.Quantity(0.0, unit).to_base_units()
    one = registry.Quantity(1.0, unit).to_base_units()
    exponents = {}
    for dimension, power in one.dimensionality.items():
        if dimension not in _DIMENSIONS:
            raise UnitError(f"unit '{symbol}' has dimension {dimension}, which FMI has no base unit for")
        exponents[_DIMENSIONS[dimension]] = power
    # pint's base units are SI except that it may pick e.g. kilogram: to_base_units is SI here
    return exponents, float(one.magnitude - zero.magnitude), float(zero.magnitude)


@cache
def resolve_unit(symbol: str) -> SiUnit:
    """The SI form of a unit symbol; raises :class:`UnitError` naming it if unknown."""
    symbol = symbol.strip()
    if symbol in ("", "1"):
        return SiUnit(())
    if symbol in UNITS:
        return SiUnit(_exponents(UNITS[symbol]))
    # a single factor may carry an offset (degC); products and quotients may not
    parts = re.split(r"([./])", symbol)
    single = _FACTOR.match(symbol) if len(parts) == 1 and symbol not in _ANGLES else None
    if single is not None and not single.group(2):
        exponents, factor, offset = _pint_factor(symbol)
        return SiUnit(_exponents(exponents), factor, offset)
    total: dict[str, float] = {}
    factor, sign = 1.0, 1
    for part in parts:
        if part in (".", "/"):
            sign = -1 if part == "/" else 1
            continue
        match = _FACTOR.match(part)
        if match is None:
            raise UnitError(f"unknown unit '{symbol}' (cannot read '{part}')")
        name, power = match.group(1), int(match.group(2) or 1) * sign
        if name in _ANGLES:
            exponents, scale = {"rad": 1}, _ANGLES[name]
        else:
            exponents, scale, offset = _pint_factor(name)
            if offset:
                raise UnitError(f"unit '{symbol}': '{name}' has an offset and cannot be part of a product")
        for base, e in exponents.items():
            total[base] = total.get(base, 0) + e * power
        factor *= scale**power
    return SiUnit(_exponents(total), factor)
