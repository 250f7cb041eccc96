"""Unit symbols to SI (fuzzyslip.cosim.units), against factors worked out by hand: the powers,
prefixes, quotients, angles and offsets that plant maps and FMUs from tools carry."""

import math

import pytest

from fuzzyslip.cosim import units
from fuzzyslip.cosim.units import UNITS, SiUnit, UnitError, resolve_unit


@pytest.mark.parametrize(
    "symbol, exponents, factor, offset",
    [
        ("", (), 1.0, 0.0),
        ("1", (), 1.0, 0.0),
        ("m", (("m", 1),), 1.0, 0.0),
        ("N.m", (("kg", 1), ("m", 2), ("s", -2)), 1.0, 0.0),
        ("N.m.s/rad", (("kg", 1), ("m", 2), ("s", -1), ("rad", -1)), 1.0, 0.0),
        ("km/h", (("m", 1), ("s", -1)), 1000.0 / 3600.0, 0.0),
        ("mm", (("m", 1),), 1e-3, 0.0),
        ("mm2", (("m", 2),), 1e-6, 0.0),
        ("cm3", (("m", 3),), 1e-6, 0.0),
        ("g.cm2", (("kg", 1), ("m", 2)), 1e-7, 0.0),
        ("N.cm", (("kg", 1), ("m", 2), ("s", -2)), 0.01, 0.0),
        ("kN.m/rad", (("kg", 1), ("m", 2), ("s", -2), ("rad", -1)), 1000.0, 0.0),
        ("ms-1", (("s", -1),), 1000.0, 0.0),
        ("s-2", (("s", -2),), 1.0, 0.0),
        ("deg", (("rad", 1),), math.pi / 180.0, 0.0),
        ("deg/s2", (("s", -2), ("rad", 1)), math.pi / 180.0, 0.0),  # in BASE_UNITS' order
        ("rev/min", (("s", -1), ("rad", 1)), 2.0 * math.pi / 60.0, 0.0),
        ("mrad", (("rad", 1),), 1e-3, 0.0),
        ("degC", (("K", 1),), 1.0, 273.15),
        ("K/W", (("kg", -1), ("m", -2), ("s", 3), ("K", 1)), 1.0, 0.0),
        ("mA", (("A", 1),), 1e-3, 0.0),
        ("mol/s", (("s", -1), ("mol", 1)), 1.0, 0.0),
        ("cd", (("cd", 1),), 1.0, 0.0),
        ("mmol.cd", (("mol", 1), ("cd", 1)), 1e-3, 0.0),
        ("degree/s", (("s", -1), ("rad", 1)), math.pi / 180.0, 0.0),
        ("turn", (("rad", 1),), 2.0 * math.pi, 0.0),
        ("turn/s", (("s", -1), ("rad", 1)), 2.0 * math.pi, 0.0),
        ("rev", (("rad", 1),), 2.0 * math.pi, 0.0),
    ],
)
def test_symbols_resolve_to_si(symbol, exponents, factor, offset):
    unit = resolve_unit(symbol)
    assert unit.exponents == exponents
    assert unit.factor == pytest.approx(factor, rel=1e-14)
    assert unit.offset == pytest.approx(offset, abs=1e-12)


# our FMUs' symbols and their SI exponents, written out by hand (in BASE_UNITS' order)
OUR_SYMBOLS = {
    "1": (),
    "m": (("m", 1),),
    "kg": (("kg", 1),),
    "s": (("s", 1),),
    "rad": (("rad", 1),),
    "N": (("kg", 1), ("m", 1), ("s", -2)),
    "N.m": (("kg", 1), ("m", 2), ("s", -2)),
    "kg.m2": (("kg", 1), ("m", 2)),
    "m/s": (("m", 1), ("s", -1)),
    "m/s2": (("m", 1), ("s", -2)),
    "rad/s": (("s", -1), ("rad", 1)),
    "rad/s2": (("s", -2), ("rad", 1)),
    "1/s": (("s", -1),),
    "rad/m": (("m", -1), ("rad", 1)),
    "rad/m2": (("m", -2), ("rad", 1)),
    "N.s/m": (("kg", 1), ("s", -1)),
    "N.m.s/m": (("kg", 1), ("m", 1), ("s", -1)),
    "N.m.s/rad": (("kg", 1), ("m", 2), ("s", -1), ("rad", -1)),
}


def test_our_symbols_resolve_exactly_without_pint(monkeypatch):
    """Every unit our FMUs use comes from the table, not pint (a build must not need it), and is
    right: exponents as written out above, factor 1, no offset."""

    def no_pint():
        raise AssertionError("pint was asked")

    assert set(UNITS) == set(OUR_SYMBOLS)
    resolve_unit.cache_clear()
    monkeypatch.setattr(units, "_registry", no_pint)
    try:
        for symbol, exponents in OUR_SYMBOLS.items():
            assert resolve_unit(symbol) == SiUnit(exponents), symbol
    finally:
        resolve_unit.cache_clear()


def test_a_resolved_unit_cannot_be_changed():
    """resolve_unit caches its answers: a unit handed out is frozen, so no caller can alter another's."""
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        resolve_unit("km/h").factor = 1.0


def test_dimensions_are_compared_by_exponents():
    assert resolve_unit("km/h").same_dimension(resolve_unit("m/s"))
    assert not resolve_unit("m").same_dimension(resolve_unit("s"))
    assert not resolve_unit("rad/s").same_dimension(resolve_unit("1/s"))  # FMI counts rad as a base unit
    assert SiUnit((("m", 1),), 2.0) != SiUnit((("m", 1),), 1.0)


@pytest.mark.parametrize(
    "symbol, message",
    [
        ("bogus", "unknown unit 'bogus'"),
        ("m/bogus", "unknown unit 'bogus'"),
        ("m//s", "unknown unit 'm//s' (cannot read '')"),
        ("m.2s", "unknown unit 'm.2s' (cannot read '2s')"),
        ("degC.m", "unit 'degC.m': 'degC' has an offset and cannot be part of a product"),
        ("pixel", "unit 'pixel' has dimension [printing_unit], which FMI has no base unit for"),
    ],
)
def test_unknown_or_unrepresentable_units_are_named(symbol, message):
    with pytest.raises(UnitError) as error:
        resolve_unit(symbol)
    assert str(error.value) == message
