"""The modified Wong law: closed-form equilibrium, limits, memory, validation."""

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from snowcontact import ParameterError, RunSpec, RutMemory, SnowCover, WongSnowLaw, contact_law, vehicle
from snowcontact.params import (
    FINAL_DENSITY_GCC,
    FINAL_DENSITY_WIDTH_M,
    GROUND_PRESSURE_RANGE_KPA,
    ICE_DENSITY_GCC,
    MIN_SNOW_DENSITY_GCC,
)
from snowcontact.snow import FINAL_DENSITY_READINGS
from snowcontact.vehicles import VehicleCorner

HMMWV = vehicle("hmmwv")


def _corner(tire_stiffness, contact_area, width):
    return VehicleCorner(660.0, 65.0, 79e3, 4325.0, tire_stiffness, 0.47, width, contact_area)


laws = st.builds(
    lambda depth, density_fraction, width, stiffness, area, reading: WongSnowLaw.for_corner(
        SnowCover(
            depth,
            # Any snow (MIN_SNOW_DENSITY_GCC to ice) lighter than the reading's final density.
            MIN_SNOW_DENSITY_GCC
            + density_fraction
            * (
                min(
                    SnowCover(final_density=reading).effective_final_density_gcc(
                        width, _corner(stiffness, area, width).static_ground_pressure_pa
                    ),
                    ICE_DENSITY_GCC,
                )
                - MIN_SNOW_DENSITY_GCC
            ),
            reading,
        ),
        _corner(stiffness, area, width),
    ),
    depth=st.floats(1e-3, 2.0),
    density_fraction=st.floats(1e-3, 0.999),
    width=st.floats(0.05, 1.5),
    stiffness=st.floats(1e4, 1e7),
    area=st.floats(1e-3, 2.0),
    reading=st.sampled_from(FINAL_DENSITY_READINGS),
)


@settings(max_examples=400, deadline=None)
@given(law=laws, fraction=st.floats(0.0, 1.0))
def test_equilibrium_satisfies_eq9_to_round_off(law, fraction):
    # Overlaps from 0 to where snow pressure reaches 600 P_w: beyond it the
    # compressible depth is below exp(-600) z_w, under double precision's range.
    overlap = fraction * (law.max_sinkage_m + 600.0 / law.kappa_per_m)
    depth = float(law.compressible_depth_m(overlap))
    tire_pressure = law.tire_stiffness_n_per_m / law.contact_area_m2 * (overlap - law.max_sinkage_m + depth)
    snow_pressure = -law.strength_pa * math.log(depth / law.max_sinkage_m)
    # Relative to the largest term of eq. 9: the tyre side k_u (delta - z_w + r) / A_c subtracts
    # lengths of size max(delta, z_w), and the snow side P_w ln(r / z_w) cannot resolve less than
    # P_w times an ulp of r / z_w; round-off in d alone is of that order.
    stiffness_per_area = law.tire_stiffness_n_per_m / law.contact_area_m2
    scale = max(stiffness_per_area * max(overlap, law.max_sinkage_m), law.strength_pa)
    assert abs(snow_pressure - tire_pressure) <= 1e-9 * scale


@settings(max_examples=400, deadline=None)
@given(law=laws, overlap=st.floats(0.0, 5.0))
def test_equilibrium_satisfies_eq10_everywhere(law, overlap):
    # Report eq. 10 derived from eq. 9: exp(-kappa (delta - d)) + d / z_w - 1 = 0.
    sinkage = float(law.sinkage_m(overlap))
    residual = math.exp(-law.kappa_per_m * (overlap - sinkage)) + sinkage / law.max_sinkage_m - 1
    # d is known to an ulp of max(delta, z_w) at best, which moves the exponent by
    # kappa times that: the residual's own condition number.
    condition = 1.0 + law.kappa_per_m * max(overlap, law.max_sinkage_m)
    assert abs(residual) < 1e-13 * condition
    assert 0.0 <= sinkage <= law.max_sinkage_m


@settings(max_examples=100, deadline=None)
@given(law=laws, fraction=st.floats(1e-6, 1.0))
def test_agrees_with_bracketing_root_finder(law, fraction):
    overlap = fraction * (law.max_sinkage_m + 30.0 / law.kappa_per_m)

    def eq10(sinkage):
        return math.exp(-law.kappa_per_m * (overlap - sinkage)) + sinkage / law.max_sinkage_m - 1

    expected = brentq(eq10, 0.0, min(overlap, law.max_sinkage_m), xtol=1e-15, rtol=1e-15)
    assert float(law.sinkage_m(overlap)) == pytest.approx(expected, rel=1e-9, abs=1e-15)


@settings(max_examples=100, deadline=None)
@given(law=laws)
def test_sinkage_and_force_are_monotone_in_load(law):
    overlap = np.linspace(0.0, 2 * law.max_sinkage_m + 20 / law.kappa_per_m, 2001)
    force, sinkage = contact_law(law, overlap)
    assert np.all(np.diff(sinkage) >= 0.0)
    assert np.all(np.diff(force) >= 0.0)


def test_hand_derived_golden_values():
    # rho_eff = 0.416604 (1 + 0.614817 / 0.33) = 1.192771 g/cm^3
    # z_w = 0.145 (1 - 0.25 / 1.192771) = 0.1146086 m, P_w = 48.36e3 * 0.25 = 12090 Pa
    snow = SnowCover.as_in_report(0.145, 0.25)
    assert snow.effective_final_density_gcc(0.33, 55e3) == pytest.approx(1.192771, rel=1e-6)
    law = WongSnowLaw.for_corner(snow, HMMWV)
    assert law.max_sinkage_m == pytest.approx(0.1146086, rel=1e-6)
    assert law.strength_pa == pytest.approx(12090.0)
    # At ground pressure P = P_w, eq. 4 gives d = z_w (1 - 1/e) = 0.0724470 m and
    # the tyre is compressed by P_w A_c / k_u = 12090 * 0.1294389 / 339000 = 4.61630 mm.
    overlap = 0.0724470 + 0.00461630
    force, sinkage = contact_law(law, overlap)
    assert float(sinkage) == pytest.approx(0.0724470, abs=2e-7)
    assert float(force) == pytest.approx(12090.0 * 0.1294389, rel=1e-4)


def test_crrel_final_density_follows_contact_pressure_and_stays_below_ice():
    # Richmond (CRREL 95-7): 0.50 g/cm^3 up to 210 kPa, 0.55 to 350, 0.60 to 700, 0.65 above.
    snow = SnowCover(0.145, 0.25)
    assert snow.final_density == "crrel" and snow.memory == "plastic"
    pressures_kpa = (1.0, 55.0, 210.0, 210.1, 350.0, 351.0, 700.0, 700.1, 1000.0)
    values = [snow.effective_final_density_gcc(0.33, p * 1e3) for p in pressures_kpa]
    assert values == [0.50, 0.50, 0.50, 0.55, 0.55, 0.60, 0.60, 0.65, 0.65]
    # HMMWV at 55 kPa: z_w = 0.145 (1 - 0.25 / 0.50) = 0.0725 m.
    assert WongSnowLaw.for_corner(snow, HMMWV).max_sinkage_m == pytest.approx(0.0725, rel=1e-12)
    # Below ice, as physics: a column of snow h deep at rho_0 pressed down by z_w keeps its mass, so it
    # reaches rho_0 h / (h - z_w) (= rho_eff, as z_w = h (1 - rho_0 / rho_eff)). For every reading, every
    # accepted static ground pressure and tyres from a car's 0.15 m to a 0.60 m flotation tyre, the snow the
    # law builds either stays below ice or is the report's literal reading, which the code flags: never a
    # default, and said to be above ice where it is offered. By hand, rho_f (1 + b_s/b) crosses ice at
    # b = b_s / (0.917 / rho_f - 1) = 0.512 m (1.19 g/cm^3 at 0.33 m); rho_f (1 + b/b_s) stays under
    # 0.823 g/cm^3 up to 0.60 m (it would reach ice at b = b_s (0.917 / rho_f - 1) = 0.738 m); CRREL's eq. 7
    # reaches ice at (0.917 - 0.519) / 0.0023 = 173 kPa and is held there.
    low_kpa, high_kpa = GROUND_PRESSURE_RANGE_KPA
    sweep_kpa = np.union1d(np.geomspace(low_kpa, high_kpa, 25), [209.9, 210.1, 349.9, 350.1, 699.9, 700.1])
    above_ice = set()
    for reading in FINAL_DENSITY_READINGS:
        cover = SnowCover(0.145, 0.25, final_density=reading)
        for width_m in np.linspace(0.15, 0.60, 10):
            for pressure_kpa in sweep_kpa:
                corner = dataclasses.replace(HMMWV, tire_width_m=float(width_m)).with_ground_pressure(pressure_kpa)
                law = WongSnowLaw.for_corner(cover, corner)
                compacted_gcc = cover.density_gcc * cover.depth_m / (cover.depth_m - law.max_sinkage_m)
                assert compacted_gcc == pytest.approx(law.final_density_gcc, rel=1e-12)
                if compacted_gcc > ICE_DENSITY_GCC * (1.0 + 1e-9):
                    above_ice.add(reading)
    assert above_ice == {"literal"}
    assert WongSnowLaw.for_corner(SnowCover.as_in_report(0.145, 0.25), HMMWV).final_density_gcc > ICE_DENSITY_GCC
    assert SnowCover().final_density != "literal" and RunSpec().final_density != "literal"
    help_text = next(f.metadata["help"] for f in dataclasses.fields(RunSpec) if f.name == "final_density")
    assert re.search(r"literal\w*, rho_f \(1 \+ b_s/b\) = [\d.]+ g/cm\^3 \(above ice", help_text), help_text


def test_crrel_eq7_final_density_hand_values():
    # rho_f = 0.519 + 0.0023 p (g/cm^3, p in kPa), at most ice.
    snow = SnowCover(0.145, 0.25, final_density="crrel-eq7")
    hand = {13.8: 0.55074, 55.0: 0.6455, 100.0: 0.749, 173.0: 0.9169, 173.1: 0.917, 400.0: 0.917}
    for pressure_kpa, rho_gcc in hand.items():
        assert snow.effective_final_density_gcc(0.33, pressure_kpa * 1e3) == pytest.approx(rho_gcc, rel=1e-12)
    # HMMWV at 55 kPa: z_w = 0.145 (1 - 0.25 / 0.6455) = 0.088842 m, against the table's 0.0725 m.
    assert WongSnowLaw.for_corner(snow, HMMWV).max_sinkage_m == pytest.approx(0.088842, rel=1e-5)


TR_01_16_TABLE_11 = np.array(
    [
        [0.13, 0.10, 160], [0.16, 0.12, 160], [0.15, 0.12, 170], [0.19, 0.15, 170], [0.16, 0.13, 160],
        [0.17, 0.14, 160], [0.18, 0.15, 170], [0.19, 0.16, 170], [0.21, 0.17, 220], [0.21, 0.17, 220],
        [0.20, 0.16, 220], [0.21, 0.17, 220], [0.20, 0.16, 220], [0.21, 0.16, 220], [0.18, 0.14, 220],
        [0.19, 0.16, 220], [0.21, 0.16, 220], [0.22, 0.17, 220], [0.21, 0.15, 220], [0.18, 0.13, 220],
        [0.18, 0.13, 220], [0.20, 0.15, 220], [0.21, 0.16, 220], [0.22, 0.17, 220], [0.22, 0.17, 220],
        [0.22, 0.17, 220], [0.14, 0.10, 110],
    ]
)  # fmt: skip
"""Shoop, ERDC/CRREL TR-01-16, Table 11 (params [S]): the CIV's field tests, its rows for the 0.38 m tyre as far
as the copy at hand gives them (snow depth m, sinkage m, density kg/m^3), less one row whose sinkage (0.90 m under
0.13 m of snow) is a misprint."""


@pytest.mark.parametrize("pressure_kpa", [40.0, 80.0, 120.0, 180.0])
def test_crrel_eq7_predicts_measured_sinkage_better_than_the_table(pressure_kpa):
    """Eq. 1's sinkage h (1 - rho_0 / rho_f) against field data the fit was not taken from here: whatever the
    CIV's contact pressure (not in the table; its tyres ran at 103 and 179 kPa inflation), eq. 7's final density
    predicts the measured sinkages of TR-01-16's Table 11 closer than the table's 0.50 g/cm^3, which predicts
    all but the lightest snow's row too shallow (by 3.5 cm on average). It shows that final densities this high fit
    the field better (higher ones would too, up to ice); the hand values above pin eq. 7's own constants."""
    depth_m, measured_m, density_gcc = TR_01_16_TABLE_11[:, 0], TR_01_16_TABLE_11[:, 1], TR_01_16_TABLE_11[:, 2] / 1e3
    errors_m = {}
    for reading in ("crrel", "crrel-eq7"):
        final_gcc = SnowCover(final_density=reading).effective_final_density_gcc(0.33, pressure_kpa * 1e3)
        errors_m[reading] = depth_m * (1.0 - density_gcc / final_gcc) - measured_m
    assert np.count_nonzero(errors_m["crrel"] < 0.0) == len(depth_m) - 1
    assert np.mean(errors_m["crrel"]) == pytest.approx(-0.0355, abs=5e-4)
    rms = {reading: float(np.sqrt(np.mean(e**2))) for reading, e in errors_m.items()}
    assert rms["crrel-eq7"] < 0.7 * rms["crrel"], rms
    assert abs(np.mean(errors_m["crrel-eq7"])) < abs(np.mean(errors_m["crrel"]))


def test_alternative_final_density_reading():
    snow = SnowCover(0.145, 0.25, final_density="alternative")
    expected = FINAL_DENSITY_GCC * (1 + 0.33 / FINAL_DENSITY_WIDTH_M)  # 0.640 g/cm^3
    assert snow.effective_final_density_gcc(0.33, 55e3) == pytest.approx(expected)
    assert expected == pytest.approx(0.6402, abs=1e-4)


def test_zero_snow_is_the_rigid_tire_spring():
    law = WongSnowLaw.for_corner(SnowCover(0.0, 0.25), HMMWV)
    overlap = np.linspace(-0.05, 0.1, 31)
    force, sinkage = contact_law(law, overlap)
    np.testing.assert_array_equal(sinkage, 0.0)
    np.testing.assert_allclose(force, HMMWV.tire_stiffness_n_per_m * np.maximum(overlap, 0.0))
    bilateral, _ = contact_law(law, overlap, unilateral=False)
    np.testing.assert_allclose(bilateral, HMMWV.tire_stiffness_n_per_m * overlap)


def test_static_sinkage_matches_eq4():
    law = WongSnowLaw.for_corner(SnowCover(0.305, 0.25), HMMWV)
    pressure = HMMWV.static_ground_pressure_pa
    overlap = float(law.overlap_at_pressure_m(pressure))
    force, sinkage = contact_law(law, overlap)
    assert float(force) == pytest.approx(HMMWV.static_load_n, rel=1e-9)
    assert float(sinkage) == pytest.approx(law.max_sinkage_m * (1 - math.exp(-pressure / law.strength_pa)))


def test_plastic_reload_below_the_rut_load_adds_no_sinkage():
    law = WongSnowLaw.for_corner(SnowCover(0.3, 0.25), vehicle("lgp"))
    heavy = 0.08
    _, rut = contact_law(law, heavy)
    light = 0.5 * heavy
    force, sinkage = contact_law(law, light, rut)
    assert float(sinkage) == float(rut)
    # The compacted snow is rigid: the tyre spring carries the overlap beyond the rut.
    assert float(force) == pytest.approx(law.tire_stiffness_n_per_m * max(light - float(rut), 0.0))
    assert float(force) < float(contact_law(law, light)[0])


def test_plastic_reload_above_the_rut_load_follows_the_virgin_curve():
    law = WongSnowLaw.for_corner(SnowCover(0.3, 0.25), vehicle("lgp"))
    _, rut = contact_law(law, 0.03)
    force, sinkage = contact_law(law, 0.09, rut)
    virgin_force, virgin_sinkage = contact_law(law, 0.09)
    assert float(sinkage) == float(virgin_sinkage) > float(rut)
    assert float(force) == float(virgin_force)


def test_rut_memory_keeps_the_deepest_sinkage():
    rut = RutMemory(0.0, 1.0, spacing_m=0.1)
    rut.commit(0.05, 0.35, 0.01, 0.04)  # presses nodes 0.1, 0.2, 0.3
    np.testing.assert_allclose(rut.sinkage_nodes_m[1:4], [0.015, 0.025, 0.035])
    assert rut.sinkage_nodes_m[0] == 0.0 and rut.sinkage_nodes_m[4] == 0.0
    rut.commit(0.15, 0.25, 0.0, 0.0)  # a lighter pass leaves the rut as it is
    np.testing.assert_allclose(rut.sinkage_nodes_m[1:4], [0.015, 0.025, 0.035])
    assert rut.sinkage_m(0.25) == pytest.approx(0.03)
    assert rut.sinkage_m(-1.0) == 0.0 and rut.sinkage_m(5.0) == 0.0


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: SnowCover(-0.1), "snow_depth_m"),
        (lambda: SnowCover(0.1, 0.0), "snow_density_gcc"),
        (lambda: SnowCover(0.1, -0.2), "snow_density_gcc"),
        (lambda: SnowCover(0.1, float("nan")), "snow_density_gcc"),
        (lambda: WongSnowLaw.for_corner(SnowCover(0.1, 1.2), HMMWV), "snow_density_gcc"),
        (lambda: WongSnowLaw.for_corner(SnowCover(0.1, 0.7, "alternative"), HMMWV), "snow_density_gcc"),
        (lambda: SnowCover(0.1, 0.25, final_density="garbled"), "final_density"),
        (lambda: SnowCover(0.1, 0.25, memory="sticky"), "snow_memory"),
    ],
)
def test_bad_snow_raises_one_line_parameter_error(make, name):
    with pytest.raises(ParameterError) as raised:
        make()
    assert raised.value.name == name
    assert isinstance(raised.value, ValueError)
    assert "\n" not in str(raised.value) and name in str(raised.value)


@settings(max_examples=200, deadline=None)
@given(law=laws, fraction=st.floats(0.0, 1.0), start_fraction=st.floats(0.0, 1.0))
def test_compaction_resistance_closed_form_equals_the_integral_of_the_pressure(law, fraction, start_fraction):
    from scipy.integrate import quad

    if law.max_sinkage_m < 1e-6:
        return
    depth = fraction * law.max_sinkage_m
    start = start_fraction * depth
    numeric, _ = quad(lambda z: -law.strength_pa * np.log1p(-z / law.max_sinkage_m), start, depth, limit=200)
    closed = float(law.compaction_resistance_n(depth, 0.33, start)) / 0.33
    assert closed == pytest.approx(numeric, rel=1e-7, abs=1e-9 * law.strength_pa * law.max_sinkage_m)


def test_compaction_resistance_limits_and_golden_value():
    law = WongSnowLaw.for_corner(SnowCover(0.145, 0.25), HMMWV)
    b = HMMWV.tire_width_m
    assert float(law.compaction_resistance_n(0.0, b)) == 0.0
    # Full compaction: u = 0, R_c = b P_w z_w = 0.33 * 12090 * 0.0725 = 289.25 N.
    assert float(law.compaction_resistance_n(law.max_sinkage_m, b)) == pytest.approx(289.25325, rel=1e-9)
    # Static sinkage at P = 55 kPa: u = exp(-P/P_w), R_c = b P_w z_w (1 - u (1 + P/P_w)) = 272.0 N.
    ratio = HMMWV.static_ground_pressure_pa / law.strength_pa
    u = math.exp(-ratio)
    static = law.sinkage_at_pressure_m(HMMWV.static_ground_pressure_pa)
    expected = b * law.strength_pa * law.max_sinkage_m * (1 - u * (1 + ratio))
    assert float(law.compaction_resistance_n(static, b)) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(272.0, abs=0.5)
    # A tyre in a rut as deep as its own sinkage compacts nothing new; a shallower rut, the rest.
    assert float(law.compaction_resistance_n(static, b, static)) == 0.0
    partial = float(law.compaction_resistance_n(static, b, 0.5 * static))
    assert 0.0 < partial < expected
    bare = WongSnowLaw.for_corner(SnowCover(), HMMWV)
    assert float(bare.compaction_resistance_n(0.0, b)) == 0.0


def test_a_rut_window_moving_on_holds_what_the_whole_rut_holds():
    """A rut that drops the nodes behind a moving vehicle (``advance``) reads and presses, where it still holds
    nodes, exactly as the whole rut does; the nodes that enter ahead are virgin."""
    rng = np.random.default_rng(4)
    whole, window = RutMemory(0.0, 40.0), RutMemory(0.0, 6.0)
    for x in np.arange(0.0, 38.0, 0.0041):
        sinkage = float(rng.uniform(0.0, 0.05))
        for rut in (whole, window):
            rut.commit(x, x + 0.0041, sinkage, sinkage * 0.9)
            rut.press(np.array([x + 0.3, x + 0.1, x + 0.2]), np.array([0.01, 0.02, sinkage]))
        window.advance(x - 1.0)
        probe = x + rng.uniform(-1.0, 4.0, 8)
        np.testing.assert_array_equal(window.sinkage_at_m(probe), whole.sinkage_at_m(probe))
        assert window.sinkage_m(float(probe[0])) == whole.sinkage_m(float(probe[0]))
    assert window.first_node > 15_000  # it moved on
    common = whole.sinkage_nodes_m.size - window.first_node  # the window reaches past the whole rut's end
    held = slice(window.first_node, window.first_node + common)
    np.testing.assert_array_equal(window.x_m[:common], whole.x_m[held])
    np.testing.assert_array_equal(window.sinkage_nodes_m[:common], whole.sinkage_nodes_m[held])
    assert np.all(window.sinkage_nodes_m[common:] == 0.0)


def _field(side: str = "both", **options):
    from snowcontact import SnowField, obstacle_scenario

    corner = vehicle("hmmwv")
    scenario = obstacle_scenario(corner, "bump1", snow=SnowCover(0.145, 0.25, memory="plastic"), obstacle_side=side)
    return SnowField(scenario, -1.0, scenario.distance_m, **options), scenario


def test_snow_field_nodes_hold_the_cover_and_a_one_sided_bump_under_its_side_only():
    field, scenario = _field("left", half_width_m=1.2)
    law = scenario.snow_law
    nodes = math.ceil((scenario.distance_m + 1) / 0.002) + 1
    assert field.sinkage_m.shape == (field.y_m.size, field.x_m.size) == (120, nodes)
    np.testing.assert_allclose(field.initial_level_m - field.ground_m, 0.145, rtol=1e-12)  # uniform cover
    np.testing.assert_allclose(field.max_sinkage_m, law.max_sinkage_m, rtol=1e-12)
    np.testing.assert_allclose(field.strength_pa, law.strength_pa, rtol=1e-12)
    bump_top = scenario.ground.elevation_m(np.array([scenario.ground.centre_m]))[0]
    crest = np.argmin(np.abs(field.x_m - scenario.ground.centre_m))
    assert np.all(field.ground_m[field.y_m > 0, crest] == pytest.approx(bump_top, abs=1e-4))
    assert np.all(field.ground_m[field.y_m < 0] == 0.0)
    np.testing.assert_array_equal(field.level_m, field.initial_level_m)  # virgin
    np.testing.assert_array_equal(field.max_pressure_pa, 0.0)


def test_snow_field_pressure_is_eq4_of_the_deepest_sinkage_and_the_level_its_rut():
    field, scenario = _field()
    law = scenario.snow_law
    sinkage = np.linspace(0.0, 0.99, field.x_m.size) * law.max_sinkage_m
    field.strips[7].sinkage_nodes_m[:] = sinkage  # a strip is a view of its row of the grid
    np.testing.assert_array_equal(field.sinkage_m[7], sinkage)
    np.testing.assert_allclose(law.sinkage_at_pressure_m(field.max_pressure_pa[7]), sinkage, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(field.initial_level_m[7] - field.level_m[7], sinkage, atol=1e-15)


def test_a_footprint_meets_the_mean_of_the_strips_it_covers():
    field, _ = _field(strip_width_m=0.1)  # strip centres at +-0.05, +-0.15, ...
    width = 0.3  # a tyre at y = 0 covers the strips at -0.15 ... 0.15
    covered = field.strips_under(0.0, width)
    assert len(covered) == 4
    for depth, strip in zip((0.01, 0.02, 0.03, 0.06), covered, strict=True):
        strip.sinkage_nodes_m[:] = depth
    np.testing.assert_allclose(field.track(0.0, width).sinkage_nodes_m, 0.03, rtol=1e-15)
    for strip in covered:
        strip.sinkage_nodes_m[:] = 0.1 / 3  # where the strips agree, their value itself, bit for bit
    np.testing.assert_array_equal(field.track(0.0, width).sinkage_nodes_m, 0.1 / 3)
    with pytest.raises(ParameterError, match=r"lateral_offset_m = 1.4 .*\|y\| <= 1.35 m for this tyre"):
        field.strips_under(1.4, width)  # a footprint half off the field


def test_a_snow_field_beyond_the_memory_budget_or_of_bad_extent_is_refused_in_one_line():
    from snowcontact import SnowField, obstacle_scenario

    scenario = obstacle_scenario(vehicle("hmmwv"), "flat", snow=SnowCover(0.145, memory="plastic"))
    # 4 GB / (5 arrays of 8 bytes x 150 strips per 2 mm) = 1333 m; 1000 km would be 3 TB.
    with pytest.raises(ParameterError, match=r"end_m = .*a field of at most 1333 m for 150 strips"):
        SnowField(scenario, 0.0, 1e6)
    for end_m in (math.nan, -1.0):
        with pytest.raises(ParameterError, match="end_m"):
            SnowField(scenario, 0.0, end_m)
    field = SnowField(scenario, 0.0, 1.0, strip_width_m=0.5)
    with pytest.raises(ParameterError, match=r"strip_width_m = 0.5 .*at most the tyre width 0.33 m"):
        field.track(0.0, 0.33)  # no strip centre under the tyre
    with pytest.raises(ParameterError, match="lateral_offset_m = nan"):
        field.track(math.nan, 0.33)
