"""The run summary: what ran, each wheel's forces and rut, and the ride measures that mean something for it."""

from __future__ import annotations

from collections.abc import Sequence

from snowcontact.models import MODELS
from snowcontact.ride import ABSORBED_POWER_LIMIT_W, SHOCK_LIMIT_G, CrossingMetrics, RunTally
from snowcontact.run_spec import RunSpec


def run_summary(spec: RunSpec, run: RunTally, ride: CrossingMetrics, warnings: Sequence[str] = ()) -> str:
    """What ran, each wheel's forces and rut, the ride measures that mean something for it, and its warnings.

    An obstacle crossing is rated by the NRMM shock; a road's steady part by absorbed
    power and ISO 2631-1 r.m.s. too. ``run`` is the run's ``RunTally``.
    """
    scenario = run.scenario
    snow = scenario.snow
    cover = "bare ground"
    surveyed = scenario.surveyed_cover(MODELS[run.model].tracks)
    if surveyed is not None:
        depth, density = surveyed
        cover = (
            f"surveyed snow up to {depth.max():g} m at {density.min():g}-{density.max():g} g/cm^3 "
            f"({snow.memory}, {snow.final_density} reading)"
        )
    elif not snow.is_bare:
        surface = "" if scenario.snow_surface == "uniform" else f", {scenario.snow_surface} surface"
        cover = (
            f"{snow.depth_m:g} m of {snow.density_gcc:g} g/cm^3 snow ({snow.memory}, {snow.final_density} reading"
            f"{surface})"
        )
    contact = f", {spec.ground_contact} contact" if MODELS[run.model].multibody else ""
    parts = []
    for wheel, lowest in run.wheel_force_min_n.items():
        label = f"{wheel} " if len(run.wheel_force_min_n) > 1 else ""
        lift_off = ", the tyre pulled on the ground" if lowest < 0.0 else ""
        lift_off = lift_off or (", the wheel left the ground" if lowest == 0.0 else "")
        parts.append(
            f"{label}normal force variation {run.wheel_force_max_n[wheel] - lowest:.1f} N "
            f"(min {lowest:.1f} N{lift_off}), {label}max rut depth {run.wheel_sinkage_max_m[wheel] * 100:.2f} cm"
        )
    vibration = ""
    if ride.absorbed_power_w is not None:
        vibration = (
            f", over the road: absorbed power {ride.absorbed_power_w:.2f} W (limit {ABSORBED_POWER_LIMIT_W:g} W), "
            f"ISO 2631-1 Wk r.m.s. {ride.weighted_rms_accel_mps2:.3f} m/s^2"
        )
    motion = ""
    if ride.mean_motion_resistance_n is not None:
        setup = spec.setup
        outcome = (
            "crossed"
            if ride.crossed
            else f"STUCK: the vehicle stopped at x = {ride.stopped_at_m:.2f} m (by {ride.stopped_by})"
        )
        motion = (
            f"; {setup.tire_model} tyre, "
            + (f"{setup.ray_law} rays" if setup.tire_model == "radial" else f"{setup.contact_force} force")
            + f", {setup.drive} drive: {outcome}, speed down to "
            f"{ride.min_speed_mps * 3.6:.2f} km/h (loss {ride.speed_loss_mps * 3.6:.2f} km/h), mean motion resistance "
            f"{ride.mean_motion_resistance_n:.0f} N"
        )
    belly = (
        f"HIGH-CENTRED: the belly reaches the snow or obstacle (clearance down to {ride.min_belly_clearance_m:.3f} m)"
        if ride.high_centred
        else f"belly clearance at least {ride.min_belly_clearance_m:.3f} m"
    )
    if run.max_belly_load_n > 0.0:
        weight_n = scenario.corner.static_load_n * len(run.wheel_force_min_n)
        belly += (
            f"; the snow carried up to {run.max_belly_load_n / 1e3:.3g} kN on the belly "
            f"({100 * run.max_belly_load_n / weight_n:.0f} % of the weight on the model's wheels)"
        )
    radial = MODELS[run.model].multibody and spec.setup.tire_model == "radial"
    profile = "radial tyre on the ground itself" if radial else f"{scenario.profile} profile"  # rays need none
    text = (
        f"{run.model} {spec.vehicle} ({scenario.corner.static_ground_pressure_pa / 1e3:.4g} kPa) over "
        f"{spec.ground_label} at {scenario.speed_kmh:g} km/h on {cover}, {profile}, "
        f"{scenario.tire_contact} tyre{contact}: " + "; ".join(parts) + f"{motion}; {belly}; at the seat: "
        f"peak acceleration {ride.peak_seat_accel_mps2:.3f} m/s^2 (unfiltered), "
        f"NRMM shock (30 Hz low-pass) {ride.peak_shock_g:.3f} g (limit {SHOCK_LIMIT_G:g} g){vibration}."
    )
    return "\n".join([text, *(f"warning: {w}" for w in warnings)])
