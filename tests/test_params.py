"""Presets and parameter validation."""

import dataclasses
import math

import pytest

from snowcontact import ParameterError, VehicleCorner, vehicle
from snowcontact.vehicles import VEHICLES


def test_hmmwv_preset_reproduces_the_reports_derived_numbers():
    corner = vehicle("hmmwv")
    assert corner.sprung_mass_kg == pytest.approx(79000 / (2 * math.pi * 1.74) ** 2)  # 661 kg
    assert corner.sprung_frequency_hz == pytest.approx(1.74)
    assert corner.unsprung_frequency_hz == pytest.approx(11.5, abs=0.01)
    assert corner.wheel_hop_damping_ratio == pytest.approx(0.415, abs=5e-4)  # the report's "42 %"
    assert corner.body_damping_ratio == pytest.approx(0.30, abs=0.005)
    assert corner.static_tire_deflection_m == pytest.approx(0.021, abs=1e-4)
    assert corner.static_ground_pressure_pa == pytest.approx(55e3)


def test_lgp_has_hmmwv_vibration_and_13p8_kpa():
    hmmwv, lgp = vehicle("hmmwv"), vehicle("lgp")
    assert lgp.static_ground_pressure_pa == pytest.approx(13.8e3)
    assert dataclasses.replace(lgp, contact_area_m2=hmmwv.contact_area_m2) == hmmwv
    assert vehicle("hmmwv", 13.8) == lgp


FIELDS = [f.name for f in dataclasses.fields(VehicleCorner)]
MAY_BE_ZERO = {"damping_n_s_per_m"}
"""An undamped corner is valid; every mass, stiffness, length and area of a corner is > 0."""


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_bad_corner_values_name_the_field(field, value):
    if field in MAY_BE_ZERO and value == 0.0:
        pytest.skip("an undamped corner is valid")
    with pytest.raises(ParameterError) as raised:
        dataclasses.replace(VEHICLES["hmmwv"], **{field: value})
    assert raised.value.name == field
    # The range a physical quantity has, not the one the error carries: non-finite values are no
    # number, a damper may be absent (>= 0), everything else must be positive.
    positive = ">= 0" if field in MAY_BE_ZERO else "> 0"
    valid = positive if math.isfinite(value) else "a finite number"
    # DEVELOPERS.md, "Errors": one line naming the parameter, the value given and the valid range.
    assert str(raised.value) == f"{field} = {value!r} is invalid: valid range is {valid}"


def test_unknown_vehicle_and_bad_pressure():
    with pytest.raises(ParameterError, match="vehicle = 'tank'"):
        vehicle("tank")
    with pytest.raises(ParameterError, match="ground_pressure_kpa"):
        vehicle("hmmwv", -5.0)


def _api_calls():
    """Calls of the Python API with an input of the wrong kind, and the parameter each must name."""
    import numpy as np

    from snowcontact import RunSpec, SnowCover, VehicleSetup, obstacle_scenario, simulate
    from snowcontact.mobility import MobilitySearch, mobility_limits
    from snowcontact.planner import speed_limit, speed_limits

    hmmwv = vehicle("hmmwv")
    flat = obstacle_scenario(hmmwv, "flat", run_up_m=1.0, run_out_m=1.0)
    return [
        (lambda: obstacle_scenario("hmmwv"), "corner"),
        (lambda: obstacle_scenario(hmmwv, snow=0.145), "snow"),
        (lambda: SnowCover(np.float32(0.145)), "snow_depth_m"),
        (lambda: VehicleSetup(cab_mounts="off"), "cab_mounts"),  # a string reads as true
        (lambda: RunSpec(chirp="no"), "chirp"),
        (lambda: dataclasses.replace(flat, steady_from_m=math.nan), "steady_from_m"),
        (lambda: dataclasses.replace(flat, steady_from_m=1e9), "steady_from_m"),
        (lambda: simulate("bump1"), "scenario"),
        (lambda: simulate(flat, "half-mujoco", rut=5), "rut"),
        (lambda: speed_limit(None), "spec"),
        (lambda: speed_limits(["bump1"]), "specs"),
        (lambda: MobilitySearch(model="quarter"), "model"),
        (lambda: MobilitySearch(tire_model="balloon"), "tire_model"),
        (lambda: mobility_limits("hmmwv", [0.25]), "vehicles"),
        (lambda: mobility_limits(["hmmwv"], 0.25), "densities_gcc"),
    ]


def test_an_api_input_of_the_wrong_kind_is_a_parameter_error_naming_it():
    for call, name in _api_calls():
        with pytest.raises(ParameterError) as raised:
            call()
        assert raised.value.name == name, str(raised.value)
