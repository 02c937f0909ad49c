"""The one units module: representation, conversion, expressions, error (values computed by hand)."""
from __future__ import annotations

import math

import pytest

from orchestrator.errors import ConfigError
from orchestrator.units import BUILTIN, Unit, UnitError, conversion, parse_unit, unit_terms


def _parse(name: str) -> Unit | None:
    return parse_unit(name, BUILTIN.get)


def test_km_per_h_to_m_per_s_is_one_over_3_6():
    f, o = conversion(BUILTIN["km/h"], BUILTIN["m/s"])
    assert f == pytest.approx(1 / 3.6, rel=1e-15) and o == 0.0
    assert 36.0 * f + o == pytest.approx(10.0)


def test_deg_c_to_kelvin_is_an_offset_of_273_15_and_back():
    assert conversion(BUILTIN["degC"], BUILTIN["K"]) == (1.0, 273.15)
    f, o = conversion(BUILTIN["K"], BUILTIN["degC"])
    assert (f, o) == (1.0, -273.15)
    f, o = conversion(BUILTIN["degF"], BUILTIN["degC"])  # 212 degF = 100 degC, 32 degF = 0 degC
    assert 212 * f + o == pytest.approx(100.0) and 32 * f + o == pytest.approx(0.0, abs=1e-12)


def test_kn_per_mm_to_n_per_m_is_1e6_also_as_an_expression():
    assert conversion(BUILTIN["kN/mm"], BUILTIN["N/m"]) == (pytest.approx(1e6), 0.0)
    composed = _parse("kN/(mm)")  # not in the table as written: read as a product
    assert composed is not None and composed.dim == BUILTIN["N/m"].dim
    assert conversion(composed, BUILTIN["N/m"])[0] == pytest.approx(1e6)


def test_expressions_compose_exponents_and_factors():
    u = _parse("N*s/m")
    assert u == Unit("N*s/m", (1, 0, -1, 0, 0, 0, 0, 0), 1.0)  # table entry
    u = _parse("N/(m*s)")
    assert u is not None and u.dim == Unit.of("x", kg=1, s=-3).dim and u.factor == 1.0
    u = _parse("kg.m2")
    assert u is not None and (u.exponent("kg"), u.exponent("m")) == (1, 2)
    u = _parse("mm/ms^2")
    assert u is not None and u.dim == BUILTIN["m/s2"].dim and u.factor == pytest.approx(1e3)
    assert _parse("degC/s") is None  # a unit with an offset only stands alone
    assert _parse("furlong/s") is None and _parse("m//s") is None


def test_unit_terms_is_the_grammar_alone():
    known = {"N", "m", "s"}.__contains__
    assert unit_terms("N/(m*s)", known) == [("N", 1), ("m", -1), ("s", -1)]
    assert unit_terms("m2/s^2", known) == [("m", 2), ("s", -2)]
    assert unit_terms("1/s", known) == [("s", -1)]
    assert unit_terms("N*x", known) is None


def test_unit_of_builds_from_named_exponents():
    u = Unit.of("rpm", 2 * math.pi / 60, rad=1, s=-1)
    assert u == BUILTIN["rpm"] and u.dimension_text() == "s^-1*rad"
    with pytest.raises(TypeError):
        Unit.of("x", meter=1)


def test_incompatible_dimensions_raise_the_one_error_type_with_one_line():
    with pytest.raises(UnitError) as info:
        conversion(BUILTIN["km/h"], BUILTIN["N"])
    msg = str(info.value)
    assert isinstance(info.value, ConfigError) and info.value.exit_code == 2
    assert "\n" not in msg
    assert msg == ("unit 'km/h' cannot be converted to 'N' (different dimensions: m*s^-1 and kg*m*s^-2)")


def test_dataaccess_and_ssp_use_the_same_unit_and_error():
    import orchestrator.dataaccess as da
    import orchestrator.ssp as ssp
    from orchestrator.dataaccess.units import lookup_unit, parse_unit_expression

    assert da.UnitError is UnitError and ssp.Unit is Unit and ssp.conversion is conversion
    assert lookup_unit("Newton") == ("force", BUILTIN["N"])
    assert lookup_unit("kg_force") == ("force", BUILTIN["kgf"])
    dim, factor = parse_unit_expression("kN/mm")
    assert dim == (("force", 1), ("length", -1)) and factor == pytest.approx(1e6)


def test_convert_between_unit_names_through_the_api():
    from orchestrator.api import UnitError, convert_between, known_unit

    f, o = convert_between("km/h", "m/s")  # 1 km/h = 1000 m / 3600 s
    assert (72.0 * f + o) == pytest.approx(20.0, rel=1e-15) and o == 0.0
    f, o = convert_between("degC", "K")  # K = degC + 273.15
    assert 25.0 * f + o == pytest.approx(298.15, rel=1e-15)
    f, o = convert_between("mm", "m")
    assert f == pytest.approx(1e-3, rel=1e-15)
    f, o = convert_between("kN*m", "N*m")  # a product of known units
    assert f == pytest.approx(1e3, rel=1e-15)
    assert known_unit("km/h") and not known_unit("furlongs")
    with pytest.raises(UnitError, match="different dimensions"):
        convert_between("N", "m/s")
    with pytest.raises(UnitError, match="unit 'furlongs' is unknown"):
        convert_between("furlongs", "m")
