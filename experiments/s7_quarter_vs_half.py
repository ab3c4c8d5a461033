"""S7: what does the half-car change against the report's quarter-car, and why?

Report section 6 recommends a half-car with body pitch. Bumps 1-3 at their test
speeds, bare and under 14.5 cm of 0.25 g/cm^3 plastic snow, envelope profile:
the analytic quarter-car against the MuJoCo half-car (front and rear wheels on
one track, the rear in the front's rut). The half-car spreads each bump into two
inputs one wheelbase apart (at 8 km/h the rear meets the bump 1.5 s after the
front) and adds pitch, so the body acceleration at the CG and at the seat,
0.81 m ahead of the CG, differ from the quarter-car's single-corner body mass.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, simulate, vehicle
from snowcontact.recording import save_recording
from snowcontact.studies import Measure, experiment_main, save_figure, save_run

STUDY = "S7"
STUDY_DIR = "s7_quarter_vs_half"
SNOW = SnowCover(0.145, 0.25, memory="plastic")
PROFILE = "envelope"
ASSUMPTION = (
    "HMMWV 55 kPa, test speed, envelope profile, plastic snow, CRREL final density, half-car data of the "
    "README's readings (N8); the half-car has the report's point tyre, vertical force and constant speed "
    "(S10 compares those)"
)


def simulate_study(quick: bool) -> dict[tuple[str, str], dict]:
    bumps = ("bump1",) if quick else ("bump1", "bump2", "bump3")
    runs = {}
    for bump in bumps:
        for cover, snow in (("bare", SnowCover()), ("snow", SNOW)):
            scenario = obstacle_scenario(
                vehicle("hmmwv"), bump, snow=snow, profile=PROFILE, run_up_m=1.0, run_out_m=2.0
            )
            runs[bump, cover] = {
                "quarter": simulate(scenario),
                "half": simulate(scenario, "half-mujoco", setup=VehicleSetup.as_in_report()),
            }
    return runs


def plot(folder: Path, bump: str, cover: str, pair: dict) -> None:
    quarter, half = pair["quarter"], pair["half"]
    figure, (force, accel, pitch) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    force.plot(quarter.time_s, quarter.front["normal_force_n"], "k--", label="quarter-car")
    for wheel in ("front", "rear"):
        force.plot(half.time_s, half.wheels[wheel]["normal_force_n"], label=f"half-car {wheel}")
    force.set(ylabel="Normal force (N)", title=f"Quarter-car vs half-car: {bump}, {cover}")
    accel.plot(quarter.time_s, quarter.body["body_accel_mps2"], "k--", label="quarter-car body")
    accel.plot(half.time_s, half.body["body_accel_cg_mps2"], label="half-car CG")
    accel.plot(half.time_s, half.body["body_accel_seat_mps2"], label="half-car seat")
    accel.set(ylabel="Body acceleration (m/s$^2$)")
    pitch.plot(half.time_s, half.body["pitch_rad"] * 1e3)
    pitch.set(xlabel="Time (s)", ylabel="Pitch (mrad)")
    force.legend()
    accel.legend()
    save_figure(figure, folder / f"{bump}_{cover}.png")


def run(folder: Path, quick: bool = False) -> list[Measure]:
    measures = []
    for (bump, cover), pair in simulate_study(quick).items():
        quarter = save_run(folder, f"{bump}_{cover}_quarter", pair["quarter"])
        half = save_run(folder, f"{bump}_{cover}_half", pair["half"])
        plot(folder, bump, cover, pair)
        save_recording(folder / f"{bump}_{cover}.rrd", {"half": pair["half"], "quarter": pair["quarter"]})
        case = f"{bump} {cover}"
        for quantity, unit, metric, file, column in (
            ("quarter-car normal force variation", "N", "ptp", quarter, "normal_force_n"),
            ("half-car front normal force variation", "N", "ptp", half, "front_normal_force_n"),
            ("half-car rear normal force variation", "N", "ptp", half, "rear_normal_force_n"),
            ("quarter-car peak body acceleration", "m/s^2", "max_abs", quarter, "body_accel_mps2"),
            ("half-car peak CG acceleration", "m/s^2", "max_abs", half, "body_accel_cg_mps2"),
            ("half-car peak seat acceleration", "m/s^2", "max_abs", half, "body_accel_seat_mps2"),
            ("half-car peak pitch", "rad", "max_abs", half, "pitch_rad"),
        ):
            measures.append(
                Measure(STUDY, f"{case}: {quantity}", unit, metric, ((file, column),), assumptions=ASSUMPTION)
            )
        measures.append(
            Measure(
                STUDY,
                f"{case}: half-car seat vs quarter-car body peak acceleration",
                "%",
                "ratio_percent",
                ((half, "body_accel_seat_mps2"), (quarter, "body_accel_mps2")),
                assumptions=ASSUMPTION,
            )
        )
    return measures


if __name__ == "__main__":
    experiment_main(sys.modules[__name__], __doc__)
