"""S5: does snow cover help a low-ground-pressure vehicle over a bump?

Report section 5, figs 19-20: a 13.8 kPa vehicle with the HMMWV's vibration
properties over bump 3 under 30.5 cm of 0.25 g/cm^3 snow, against bare ground.
The speed is not stated: 16 km/h (the bump 3 test speed). The report's
reduction is withheld: it is a held-out check, not an input.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from snowcontact import SnowCover, obstacle_scenario, simulate, vehicle
from snowcontact.recording import save_recording
from snowcontact.studies import Measure, experiment_main, plot_rut_profile, save_figure, save_run

STUDY = "S5"
STUDY_DIR = "s5_low_ground_pressure"
SNOW = SnowCover.as_in_report(0.305, 0.25)
SPEED_KMH = 16.0
ASSUMPTION = (
    "lgp 13.8 kPa, bump 3, 16 km/h (speed not stated), point profile, the report's readings: literal final "
    "density, elastic snow"
)


def simulate_study(quick: bool) -> dict:
    run_out = 2.0 if quick else 5.0
    return {
        cover: simulate(
            obstacle_scenario(
                vehicle("lgp"), "bump3", SPEED_KMH, run_up_m=1.0, run_out_m=run_out, snow=snow, profile="point"
            )
        )
        for cover, snow in (("bare", SnowCover.as_in_report()), ("snow", SNOW))
    }


def plot(folder: Path, runs: dict) -> None:
    figure, axis = plt.subplots(figsize=(8, 4))
    for cover, result in runs.items():
        axis.plot(result.x_m, result.front["normal_force_n"], label=cover)
    axis.set(
        xlabel="Distance (m)",
        ylabel="Normal force (N)",
        title="Low-ground-pressure vehicle (13.8 kPa): bump 3: snow depth 30.5 cm",
    )
    axis.legend()
    save_figure(figure, folder / "normal_force.png")
    figure, axis = plt.subplots(figsize=(8, 4))
    plot_rut_profile(axis, runs["snow"], "Predicted rut profile: 13.8 kPa, 30.5 cm of snow")
    axis.set_xlabel("Distance (m)")
    save_figure(figure, folder / "rut_profile.png")


def run(folder: Path, quick: bool = False) -> list[Measure]:
    runs = simulate_study(quick)
    files = {cover: save_run(folder, cover, result) for cover, result in runs.items()}
    plot(folder, runs)
    save_recording(folder / "s5_low_ground_pressure.rrd", runs, scene_run="snow")
    return [
        Measure(
            STUDY,
            "normal force variation reduction by snow",
            "%",
            "reduction_percent",
            ((files["bare"], "normal_force_n"), (files["snow"], "normal_force_n")),
            assumptions=ASSUMPTION,
        ),
        Measure(
            STUDY,
            "body acceleration variation reduction by snow",
            "%",
            "reduction_percent",
            ((files["bare"], "body_accel_mps2"), (files["snow"], "body_accel_mps2")),
            assumptions=ASSUMPTION,
        ),
        Measure(
            STUDY,
            "rut profile variation (compacted surface, peak to peak)",
            "m",
            "ptp",
            ((files["snow"], "surface_m"),),
            assumptions=ASSUMPTION,
        ),
        Measure(STUDY, "ground profile variation", "m", "ptp", ((files["snow"], "ground_m"),), assumptions=ASSUMPTION),
        Measure(STUDY, "max rut depth", "m", "max", ((files["snow"], "sinkage_m"),), assumptions=ASSUMPTION),
    ]


if __name__ == "__main__":
    experiment_main(sys.modules[__name__], __doc__)
