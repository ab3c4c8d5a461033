"""Ground profiles and wheel-following modes."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from snowcontact import OBSTACLES, ChirpGround, CircularBump, FlatGround, iso_8608_road, wheel_following
from snowcontact.terrain import (
    BumpEnvelope,
    iso_8608_reference_psd_m3,
    report_modified_bump,
    sampled_envelope,
)


@pytest.mark.parametrize("name", list(OBSTACLES))
def test_bump_is_a_circular_chord(name):
    preset = OBSTACLES[name]
    bump = preset.placed(2.0)
    x = np.linspace(1.0, 4.0, 30001)
    z = bump.elevation_m(x)
    assert z.max() == pytest.approx(preset.height_m, rel=1e-6)
    assert np.all(z[(x < 2.0) | (x > 2.0 + preset.chord_m)] == 0.0)
    # Every point of the arc lies on the circle of radius r_o centred at h - r_o.
    on = z > 0
    radius = (x[on] - bump.centre_m) ** 2 + (z[on] - preset.height_m + bump.radius_m) ** 2
    np.testing.assert_allclose(np.sqrt(radius), bump.radius_m, rtol=1e-12)


def test_report_modified_bump1_by_hand():
    # r_o = (0.305^2/4 + 0.0762^2) / (2 0.0762) = 0.190700 m; r_t + r_o = 0.660600 m.
    # HO = 0.660600 - 0.021 - 0.0762 = 0.563400 m; OG = sqrt(0.43639236 - 0.31741956) = 0.344924 m;
    # sin(beta) = 0.5634 / 0.6606 = 0.852861; h_m = 0.1907 (1 - 0.852861) = 0.0280594 m.
    bump = OBSTACLES["bump1"].placed(0.0)
    modified = report_modified_bump(bump, 0.4699, 0.021)
    assert modified.chord_m / 2 == pytest.approx(0.344924, abs=2e-6)
    assert modified.height_m == pytest.approx(0.0280594, abs=2e-7)
    assert modified.centre_m == pytest.approx(bump.centre_m)


@pytest.mark.parametrize("name", list(OBSTACLES))
def test_envelope_keeps_height_widens_and_matches_brute_force(name):
    bump = OBSTACLES[name].placed(1.0)
    radius = 0.45
    envelope = BumpEnvelope(bump, radius)
    x = np.linspace(0.0, 3.0, 6001)
    exact = envelope.elevation_m(x)
    assert exact.max() == pytest.approx(bump.height_m, rel=1e-9)
    assert np.all(exact >= bump.elevation_m(x) - 1e-12)
    support = x[exact > 1e-9]
    assert support.min() < bump.leading_edge_m and support.max() > bump.trailing_edge_m
    brute = sampled_envelope(bump, radius, 0.0, 3.0, spacing_m=2e-4).elevation_m(x)
    # The grid misses a bump edge by up to half a spacing; the edge slope is below 1.5.
    np.testing.assert_allclose(brute, exact, atol=1.5 * 2e-4 / 2)


def test_wheel_following_modes():
    bump = OBSTACLES["bump2"].placed(1.0)
    assert wheel_following(bump, "point", 0.47, 0.02, 0, 3) is bump
    assert isinstance(wheel_following(bump, "envelope", 0.47, 0.02, 0, 3), BumpEnvelope)
    assert isinstance(wheel_following(bump, "report", 0.47, 0.02, 0, 3), CircularBump)
    flat = FlatGround()
    assert wheel_following(flat, "report", 0.47, 0.02, 0, 3) is flat


def test_chirp_is_the_reports_formula():
    ground = ChirpGround(0.0254, 0.0, 15.0, 60.0, speed_mps=2.0)
    t = np.linspace(0, 60, 12001)
    expected = 0.0254 * np.sin(2 * np.pi * (15.0 * t**2 / 120.0))
    np.testing.assert_allclose(ground.elevation_m(2.0 * t), expected, atol=1e-12)
    assert ground.elevation_m(np.array([-1.0, 130.0])).tolist() == [0.0, 0.0]


@pytest.mark.parametrize("road_class", ["A", "C", "E"])
def test_iso_8608_road_variance_is_the_psd_integral(road_class):
    road = iso_8608_road(road_class, length_m=2000.0, seed=3, spacing_m=0.05)
    reference = iso_8608_reference_psd_m3(road_class)
    variance, _ = quad(lambda n: reference * (n / 0.1) ** -2, 0.011, 2.83)
    assert np.var(road.heights_m) == pytest.approx(variance, rel=0.15)
    again = iso_8608_road(road_class, length_m=2000.0, seed=3, spacing_m=0.05)
    np.testing.assert_array_equal(road.heights_m, again.heights_m)
    assert not np.array_equal(road.heights_m, iso_8608_road(road_class, 2000.0, 4, 0.05).heights_m)
    assert math.isclose(iso_8608_reference_psd_m3("H"), 262144e-6)


@pytest.mark.parametrize("name", list(OBSTACLES))
def test_report_profile_never_raises_a_bump(name):
    bump = OBSTACLES[name].placed(1.0)
    modified = report_modified_bump(bump, 0.4699, 0.021)
    assert modified.height_m <= bump.height_m
    assert modified.chord_m > bump.chord_m
