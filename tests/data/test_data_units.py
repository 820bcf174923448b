"""Units and header parsing: conversions checked against the units' definitions."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import ogdenfit as of
from ogdenfit.data import DataError
from ogdenfit.data.columns import split_header
from ogdenfit.data.units import quantity_to_si, scale_to_si

# definitions (not pint): standard gravity 9.80665 m/s^2, pound 0.45359237 kg, inch 0.0254 m,
# mmHg = 13.5951 g/cm^3 * g * 1 mm, cmH2O = 1 g/cm^3 * g * 1 cm
G = 9.80665
PRESSURES = {
    "Pa": 1.0,
    "kPa": 1e3,
    "MPa": 1e6,
    "bar": 1e5,
    "mbar": 1e2,
    "psi": 0.45359237 * G / 0.0254**2,
    "mmHg": 13595.1 * G * 1e-3,
    "cmH2O": 1000.0 * G * 1e-2,
    "N/mm^2": 1e6,
    "kgf/cm^2": G * 1e4,
}
FLOWS = {
    "m^3/s": 1.0,
    "m3/s": 1.0,
    "mL/min": 1e-6 / 60,
    "ml/min": 1e-6 / 60,
    "uL/s": 1e-9,
    "µL/s": 1e-9,
    "uL/min": 1e-9 / 60,
    "L/h": 1e-3 / 3600,
    "cc/min": 1e-6 / 60,
}


@pytest.mark.parametrize("unit,factor", sorted(PRESSURES.items()))
def test_pressure_units_convert_by_their_definition(unit: str, factor: float) -> None:
    assert scale_to_si(unit, "pressure") == pytest.approx(factor, rel=1e-9)


@pytest.mark.parametrize("unit,factor", sorted(FLOWS.items()))
def test_flow_units_convert_by_their_definition(unit: str, factor: float) -> None:
    assert scale_to_si(unit, "volume_rate") == pytest.approx(factor, rel=1e-12)


def test_lengths_volumes_times_masses() -> None:
    assert scale_to_si("mm", "length") == pytest.approx(1e-3)
    assert scale_to_si("in", "length") == pytest.approx(0.0254)
    assert scale_to_si("mL", "volume") == pytest.approx(1e-6)
    assert scale_to_si("mm3", "volume") == pytest.approx(1e-9)
    assert scale_to_si("min", "time") == pytest.approx(60.0)
    assert scale_to_si("ms", "time") == pytest.approx(1e-3)
    assert scale_to_si("g/s", "mass_rate") == pytest.approx(1e-3)
    assert scale_to_si("g/min", "mass_rate") == pytest.approx(1e-3 / 60)
    assert scale_to_si("%", "dimensionless") == pytest.approx(0.01)
    assert scale_to_si("-", "dimensionless") == 1.0


def test_quantity_arguments() -> None:
    assert quantity_to_si("10 mm", "length", "r0") == pytest.approx(0.01)
    assert quantity_to_si(0.01, "length", "r0") == 0.01
    assert quantity_to_si("1.26 g/cm^3", "density", "density") == pytest.approx(1260.0)
    with pytest.raises(ValueError, match="r0"):
        quantity_to_si("10 kPa", "length", "r0")
    with pytest.raises(ValueError, match="r0"):
        quantity_to_si("ten", "length", "r0")


def test_unknown_unit_suggests_close_spelling() -> None:
    with pytest.raises(DataError, match=r"unknown unit 'KPa'.*'kPa'"):
        scale_to_si("KPa", "pressure")


def test_wrong_kind_of_unit_is_named() -> None:
    with pytest.raises(DataError, match="length.*expected a pressure"):
        scale_to_si("mm", "pressure")


def test_bare_number_is_not_a_unit() -> None:
    with pytest.raises(DataError, match="bare number"):
        scale_to_si("1000", "pressure")


@pytest.mark.parametrize(
    "header,expected",
    [
        ("pressure [kPa]", ("pressure", "kPa")),
        ("pressure (kPa)", ("pressure", "kPa")),
        ("pressure {kPa}", ("pressure", "kPa")),
        ("p / mmHg", ("p", "mmHg")),
        ("radius_mm", ("radius_mm", None)),
        ("  time [ s ] ", ("time", "s")),
    ],
)
def test_split_header(header: str, expected: tuple[str, str | None]) -> None:
    assert split_header(header) == expected


@pytest.mark.parametrize(
    "header",
    ["pressure [kPa]", "pressure (kPa)", "pressure_kPa", "p / kPa", "Pressure [kPa]", "p_kPa"],
)
def test_pressure_header_forms_give_the_same_si_values(header: str) -> None:
    kpa = np.array([0.0, 1.5, 3.25])
    df = pd.DataFrame({"stretch": [1.0, 1.2, 1.4], header: kpa})
    data = of.load_calibration(df)
    np.testing.assert_allclose(data.value, kpa * 1e3, rtol=1e-14)
    assert data.kinds == ("inflation",)


@pytest.mark.parametrize(
    "header,values,convert",
    [
        ("radius_mm", [10.0, 12.0, 15.0], lambda v: v / 10.0),
        ("radius [cm]", [1.0, 1.2, 1.5], lambda v: v / 1.0),
        ("diameter [mm]", [20.0, 24.0, 30.0], lambda v: v / 20.0),
        ("circumference [mm]", [62.8, 75.0, 90.0], lambda v: v / (2 * math.pi * 10.0)),
        (
            "volume [mL]",
            [4.18879, 8.0, 12.0],
            lambda v: np.cbrt(v * 1e-6 / (4 / 3 * math.pi * 1e-6)),
        ),
    ],
)
def test_geometry_columns_become_stretch(header: str, values: list[float], convert) -> None:
    df = pd.DataFrame({header: values, "pressure [Pa]": [0.0, 10.0, 20.0]})
    data = of.load_calibration(df, r0="10 mm")
    np.testing.assert_allclose(data.stretch, convert(np.array(values)), rtol=1e-12)
    assert data.chambers["1"].r0 == pytest.approx(0.01)


def test_units_argument_fills_headers_without_unit() -> None:
    df = pd.DataFrame({"lam": [1.0, 1.1], "P_sensor": [2.0, 3.0]})
    data = of.load_calibration(df, columns={"pressure": "P_sensor"}, units={"pressure": "mbar"})
    np.testing.assert_allclose(data.value, [200.0, 300.0])


def test_unit_given_twice_must_agree() -> None:
    df = pd.DataFrame({"stretch": [1.0, 1.1], "pressure [kPa]": [2.0, 3.0]})
    assert len(of.load_calibration(df, units={"pressure": "kPa"})) == 2
    with pytest.raises(DataError, match="says unit 'kPa'"):
        of.load_calibration(df, units={"pressure": "bar"})


def test_missing_unit_is_an_error_not_a_guess() -> None:
    df = pd.DataFrame({"stretch": [1.0, 1.1], "pressure": [2.0, 3.0]})
    with pytest.raises(DataError, match=r"no unit.*units=\{'pressure': 'kPa'\}"):
        of.load_calibration(df)


def test_number_after_a_name_is_not_a_scale_factor() -> None:
    # "stretch_2" must not be read as "stretch in units of 2"
    df = pd.DataFrame({"stretch_2": [1.0, 1.1], "pressure [kPa]": [2.0, 3.0]})
    with pytest.raises(DataError, match="no stretch"):
        of.load_calibration(df)


# ---------------------------------------------------------------------------- one unit table
def test_each_family_of_the_table_reads_its_own_units() -> None:
    from ogdenfit.data import units

    for family, fam in units.FAMILIES.items():
        assert scale_to_si(fam.si, family) == pytest.approx(1.0, rel=1e-12), family
        if family != "dimensionless":
            assert quantity_to_si(f"2 {fam.si}", family, "x") == pytest.approx(2.0, rel=1e-12)
        # every unit offered in messages is a unit of that family
        for example in (*fam.examples, fam.example):
            assert units.family_of(units.parse_unit(example)) == family, (family, example)
    # each family has its own dimensions, so a quantity names one family
    dims = [str(units.parse_unit(fam.si).dimensionality) for fam in units.FAMILIES.values()]
    assert len(set(dims)) == len(dims)


def test_viscosity_and_density_by_definition() -> None:
    # 1 P = 0.1 Pa s (poise), 1 cP = 1 mPa s; 1 g/cm^3 = 1000 kg/m^3
    assert scale_to_si("cP", "viscosity") == pytest.approx(1e-3, rel=1e-12)
    assert scale_to_si("mPa*s", "viscosity") == pytest.approx(1e-3, rel=1e-12)
    assert quantity_to_si("1.2 Pa*s", "viscosity", "viscosity") == pytest.approx(1.2)
    assert scale_to_si("g/mL", "density") == pytest.approx(1000.0, rel=1e-12)


def test_words_of_the_table_in_messages() -> None:
    from ogdenfit.data import units

    assert units.kind_of(units.parse_unit("kPa")) == "a pressure"
    assert units.kind_of(units.parse_unit("m^2")) == "a quantity of dimensions [length] ** 2"
    assert units.FAMILIES["length"].described == "a length (e.g. m, cm, mm, um)"
    with pytest.raises(DataError, match=r"unit 'Pa\*s' is a viscosity; expected a length"):
        scale_to_si("Pa*s", "length")
    assert units.family_of_si("Pa") == "pressure" and units.family_of_si("1") == "dimensionless"
    assert (
        units.family_of_si("") == "dimensionless" and units.family_of_si("m^3/s") == "volume_rate"
    )
    with pytest.raises(KeyError):
        units.family_of_si("kPa")  # not an SI unit


def test_numbers_as_text_are_si() -> None:
    # "0.012" is a number in SI, like 0.012 (the command line passes text)
    assert quantity_to_si("0.012", "length", "--r0") == 0.012
    assert quantity_to_si("3.6 µL/h", "volume_rate", "--rate") == pytest.approx(1e-12)
    with pytest.raises(DataError, match="must be finite"):
        quantity_to_si("nan", "length", "--r0")
