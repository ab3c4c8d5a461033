"""S11: where are the quarter- and half-car good enough, and where does the whole vehicle differ?

Bumps 1 and 3 at their test speeds, bare and under 14.5 cm of 0.25 g/cm^3 snow (CRREL final
density, plastic), with the default setup (radial tyre, torque drive): the MuJoCo quarter-car,
the half-car and the full car, the last with its cab on its four body mounts and with the cab
rigid, over a bump across the lane and over one under the left track only. For each: the front
(left) normal force variation, the peak seat acceleration, pitch and roll; the normal force of the
simpler models against the full car's (NRMSE); and what the cab mounts do to the seat, which the
report names as a likely reason its predicted body acceleration exceeds the measured (section 4).
The full car over the one-sided bump in snow runs on a 2-D snow field over the lane: its figure
and recording show the four wheels' ruts across the lane as they grow.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, simulate, vehicle
from snowcontact.multibody.results import FRAME_INTERVAL_S
from snowcontact.recording import save_recording
from snowcontact.runs import lane_field
from snowcontact.scenario import TRACK_Y_M
from snowcontact.studies import Measure, experiment_main, save_figure, save_run

STUDY = "S11"
STUDY_DIR = "s11_full_vehicle"
SNOW = SnowCover(0.145, 0.25)
MODELS = {
    "quarter": ("quarter-mujoco", True),
    "half": ("half-mujoco", True),
    "full": ("full-mujoco", True),
    "full, rigid cab": ("full-mujoco", False),
}
"""Model label: (model, cab on its mounts)."""
FRONT = {"quarter-mujoco": "normal_force_n", "half-mujoco": "front_normal_force_n"}
SEAT = {"quarter-mujoco": "body_accel_mps2"}
ASSUMPTION = (
    "HMMWV 55 kPa, test speed, 14.5 cm of 0.25 g/cm^3 snow, CRREL final density, plastic snow; radial tyre, "
    "torque drive (PI speed control); full car: cab on four 10 Hz body mounts (an assumption) or rigid"
)


def _front(model: str) -> str:
    return FRONT.get(model, "front_left_normal_force_n")


def _seat(model: str) -> str:
    return SEAT.get(model, "body_accel_seat_mps2")


def simulate_study(quick: bool) -> dict[tuple[str, str, str, str], object]:
    """Runs keyed by (bump, cover, obstacle side, model label)."""
    bumps = ("bump1",) if quick else ("bump1", "bump3")
    run_out = 1.0 if quick else 2.0
    runs = {}
    for bump in bumps:
        for cover, snow in (("bare", SnowCover()), ("snow", SNOW)):
            for side in ("both", "left"):
                scenario = obstacle_scenario(
                    vehicle("hmmwv"), bump, snow=snow, run_up_m=1.0, run_out_m=run_out, obstacle_side=side
                )
                for label, (model, cab_mounts) in MODELS.items():
                    if side == "left" and model != "full-mujoco":
                        continue  # one-sided bumps need two wheel tracks
                    # On virgin snow a run on the lane's field is the run on its tracks' ruts (to round-off).
                    on_field = (cover, side, label) == ("snow", "left", "full")
                    runs[bump, cover, side, label] = simulate(
                        scenario,
                        model,
                        setup=VehicleSetup(cab_mounts=cab_mounts),
                        field=lane_field(scenario, model) if on_field else None,
                        frame_interval_s=FRAME_INTERVAL_S if on_field else None,
                    )
    return runs


def plot_snow_field(folder: Path, bump: str, result) -> None:
    """The ruts the full car left across the lane, and how deep they are along its left and right tracks."""
    frames = result.snow_field
    depth_cm = (frames.initial_level_m - frames.final_level_m) * 100
    figure, (plan, along) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    image = plan.pcolormesh(frames.x_m, frames.y_m, depth_cm, cmap="Blues", shading="nearest")
    figure.colorbar(image, ax=(plan, along), label="Rut depth (cm)")  # both axes keep one width
    plan.set(ylabel="Across the lane, left + (m)", title=f"{bump} under the left track only, 14.5 cm of snow")
    for y_m, name in ((TRACK_Y_M, "left track"), (-TRACK_Y_M, "right track")):
        strip = int(abs(frames.y_m - y_m).argmin())
        along.plot(frames.x_m, depth_cm[strip], label=name)
        along.plot(
            frames.x_m, (frames.ground_m[strip] - frames.ground_m[strip].min()) * 100, ":", label=f"{name}: ground"
        )
    along.set(xlabel="Distance (m)", ylabel="Rut depth, ground (cm)")
    along.legend(fontsize=7)
    save_figure(figure, folder / f"{bump}_snow_field.png")


def plot(folder: Path, bump: str, runs: dict) -> None:
    figure, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    for column, cover in enumerate(("bare", "snow")):
        force, seat, angle = axes[:, column]
        for (b, c, side, label), result in runs.items():
            if b != bump or c != cover:
                continue
            name = f"{label}, bump under {'the left track' if side == 'left' else 'both tracks'}"
            style = ":" if side == "left" else "-"
            force.plot(result.x_m, result.front["normal_force_n"] / 1e3, style, label=name)
            seat.plot(result.x_m, result.seat_accel_mps2, style, label=name)
            if "roll_rad" in result.body and side == "left":
                angle.plot(result.x_m, result.body["roll_rad"] * 1e3, style, label=f"{label}: roll")
            if "pitch_rad" in result.body and side == "both":
                angle.plot(result.x_m, result.body["pitch_rad"] * 1e3, "--", label=f"{label}: pitch")
        force.set(ylabel="Front (left) normal force (kN)", title=f"{bump}, {cover}")
        seat.set(ylabel="Seat acceleration (m/s^2)")
        angle.set(xlabel="Distance (m)", ylabel="Angle (mrad)")
    axes[0, 0].legend(fontsize=7)
    axes[2, 0].legend(fontsize=7)
    save_figure(figure, folder / f"{bump}.png")


def run(folder: Path, quick: bool = False) -> list[Measure]:
    runs = simulate_study(quick)
    files = {key: save_run(folder, "_".join(key).replace(", ", "_").replace(" ", "_"), r) for key, r in runs.items()}
    measures = []
    for bump in sorted({key[0] for key in runs}):
        plot(folder, bump, runs)
        one_sided = runs[bump, "snow", "left", "full"]
        plot_snow_field(folder, bump, one_sided)
        save_recording(folder / f"{bump}_left_snow_field.rrd", {"full_left_snow": one_sided})
        save_recording(
            folder / f"{bump}.rrd",
            {
                f"{label}_{side}_{cover}": r
                for (b, cover, side, label), r in runs.items()
                if b == bump and side == "both"
            },
        )
        for (b, cover, side, label), file in files.items():
            if b != bump:
                continue
            model = MODELS[label][0]
            case = f"{bump} {cover}, bump under {'the left track' if side == 'left' else 'both tracks'}, {label}"
            measures += [
                Measure(STUDY, f"{case}: front normal force variation", "N", "ptp", ((file, _front(model)),)),
                Measure(STUDY, f"{case}: peak seat acceleration", "m/s^2", "max_abs", ((file, _seat(model)),)),
            ]
            if model != "quarter-mujoco":
                measures.append(Measure(STUDY, f"{case}: peak pitch", "rad", "max_abs", ((file, "pitch_rad"),)))
            if model == "full-mujoco":
                measures.append(Measure(STUDY, f"{case}: peak roll", "rad", "max_abs", ((file, "roll_rad"),)))
        for cover in ("bare", "snow"):
            full = files[bump, cover, "both", "full"]
            for label in ("quarter", "half"):
                simpler = files[bump, cover, "both", label]
                measures.append(
                    Measure(
                        STUDY,
                        f"{bump} {cover}, bump under both tracks: {label}-car front normal force against the full car",
                        "% NRMSE",
                        "nrmse_percent",
                        ((simpler, _front(MODELS[label][0])), (full, "front_left_normal_force_n")),
                    )
                )
            for side in ("both", "left"):
                mounted, rigid = files[bump, cover, side, "full"], files[bump, cover, side, "full, rigid cab"]
                measures.append(
                    Measure(
                        STUDY,
                        f"{bump} {cover}, bump under {side}: peak seat acceleration on cab mounts against a rigid cab",
                        "%",
                        "ratio_percent",
                        ((mounted, "body_accel_seat_mps2"), (rigid, "body_accel_seat_mps2")),
                    )
                )
    return [dataclasses.replace(m, assumptions=ASSUMPTION) for m in measures]


if __name__ == "__main__":
    experiment_main(sys.modules[__name__], __doc__)
