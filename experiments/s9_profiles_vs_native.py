"""S9: which wheel-following profile does a real round wheel produce?

The report's quarter-car follows the ground as a point, then as its modified
chord (eqs. 11-14). The exact rigid-wheel envelope keeps the bump's height and
widens it. MuJoCo's own contact of a round tyre on the bump mesh (native
contact, no profile at all) is the independent check: on bare bumps 1-3 at the
test speeds, compare each profile's normal force with it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from snowcontact import obstacle_scenario, simulate, vehicle
from snowcontact.recording import save_recording
from snowcontact.studies import Measure, experiment_main, save_figure, save_run

STUDY = "S9"
STUDY_DIR = "s9_profiles_vs_native"
PROFILES = ("point", "report", "envelope")
ASSUMPTION = "HMMWV, bare bump at test speed; native: sphere tyre, force along the contact normal"


def simulate_study(quick: bool) -> dict[str, dict]:
    bumps = ("bump1",) if quick else ("bump1", "bump2", "bump3")
    runs = {}
    for bump in bumps:
        runs[bump] = {
            profile: simulate(obstacle_scenario(vehicle("hmmwv"), bump, profile=profile, run_out_m=2.0))
            for profile in PROFILES
        }
        runs[bump]["native"] = simulate(
            obstacle_scenario(vehicle("hmmwv"), bump, run_out_m=2.0, profile="point"),
            "quarter-mujoco",
            ground_contact="native",
        )
    return runs


def plot(folder: Path, runs: dict[str, dict]) -> None:
    figure, axes = plt.subplots(len(runs), 1, figsize=(8, 3.2 * len(runs)), squeeze=False)
    for axis, (bump, by_profile) in zip(axes[:, 0], runs.items(), strict=True):
        for label, result in by_profile.items():
            axis.plot(result.x_m, result.front["normal_force_n"], "k" if label == "native" else "-", label=label)
        axis.set(
            xlim=(4.0, 7.5), ylabel="Normal force (N)", title=f"Wheel-following profiles vs native contact: {bump}"
        )
        axis.legend()
    axes[-1, 0].set_xlabel("Distance (m)")
    save_figure(figure, folder / "profiles_vs_native.png")


def run(folder: Path, quick: bool = False) -> list[Measure]:
    runs = simulate_study(quick)
    plot(folder, runs)
    measures = []
    for bump, by_profile in runs.items():
        files = {label: save_run(folder, f"{bump}_{label}", result) for label, result in by_profile.items()}
        save_recording(folder / f"{bump}.rrd", by_profile, scene_run="native")
        for label, file in files.items():
            measures.append(
                Measure(
                    STUDY,
                    f"{bump} {label}: peak normal force",
                    "N",
                    "max",
                    ((file, "normal_force_n"),),
                    assumptions=ASSUMPTION,
                )
            )
        for profile in PROFILES:
            measures.append(
                Measure(
                    STUDY,
                    f"{bump} {profile} vs native: peak normal force difference",
                    "%",
                    "ratio_percent",
                    ((files[profile], "normal_force_n"), (files["native"], "normal_force_n")),
                    assumptions=ASSUMPTION,
                )
            )
    return measures


if __name__ == "__main__":
    experiment_main(sys.modules[__name__], __doc__)
