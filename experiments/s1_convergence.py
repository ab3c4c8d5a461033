"""S1: does the deformable-snow model converge to the rigid one when the snow vanishes?

Report section 4, figs 10-11: bump 3 at 16 km/h, rigid ground against 5 cm of
0.02 g/cm^3 snow (near-zero strength). The snow model should give the rigid
normal force and body acceleration; we report the normal-force NRMSE.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from snowcontact import SnowCover, obstacle_scenario, simulate, vehicle
from snowcontact.recording import save_recording
from snowcontact.studies import Measure, experiment_main, save_figure, save_run

STUDY = "S1"
STUDY_DIR = "s1_convergence"
NEAR_ZERO_SNOW = SnowCover.as_in_report(0.05, 0.02)


def simulate_study(quick: bool) -> dict:
    run_out = 2.0 if quick else 5.0
    common = dict(profile="point", run_up_m=1.0, run_out_m=run_out)  # the report's quarter-car
    rigid = obstacle_scenario(vehicle("hmmwv"), "bump3", **common)
    snow = obstacle_scenario(vehicle("hmmwv"), "bump3", snow=NEAR_ZERO_SNOW, **common)
    return {"rigid": simulate(rigid), "snow": simulate(snow)}


def plot(folder: Path, runs: dict) -> None:
    figure, (force, accel) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for label, result in runs.items():
        style = "-" if label == "rigid" else "--"
        force.plot(result.x_m, result.front["normal_force_n"], style, label=label)
        accel.plot(result.x_m, result.body["body_accel_mps2"], style, label=label)
    force.set(ylabel="Normal force (N)", title="Rigid and low-density snow cover: bump 3, snow depth 5 cm")
    accel.set(xlabel="Distance (m)", ylabel="Body acceleration (m/s$^2$)")
    force.legend()
    save_figure(figure, folder / "s1_convergence.png")


def run(folder: Path, quick: bool = False) -> list[Measure]:
    runs = simulate_study(quick)
    files = {label: save_run(folder, label, result) for label, result in runs.items()}
    plot(folder, runs)
    save_recording(folder / "s1_convergence.rrd", runs)
    assumption = "bump 3 at 16 km/h, point profile, 0.02 g/cm^3 and 5 cm of snow"
    return [
        Measure(
            STUDY,
            "normal force NRMSE, snow vs rigid",
            "%",
            "nrmse_percent",
            ((files["snow"], "normal_force_n"), (files["rigid"], "normal_force_n")),
            assumptions=assumption,
        ),
        Measure(
            STUDY,
            "normal force variation, rigid",
            "N",
            "ptp",
            ((files["rigid"], "normal_force_n"),),
            assumptions=assumption,
        ),
        Measure(
            STUDY,
            "normal force variation, near-zero snow",
            "N",
            "ptp",
            ((files["snow"], "normal_force_n"),),
            assumptions=assumption,
        ),
    ]


if __name__ == "__main__":
    experiment_main(sys.modules[__name__], __doc__)
