"""S8: does it matter that compacted snow keeps its rut?

The report's snow is elastic (memoryless); real snow is plastic. A
low-ground-pressure vehicle (13.8 kPa, where sinkage is far from full
compaction) crosses bump 3 under 30.5 cm of 0.25 g/cm^3 snow as a half-car:
with elastic snow the rear wheel sinks into fresh snow, with plastic snow it
rides the front wheel's rut. A second pass in the old ruts meets compacted snow
from the start. The report's test protocol split old tracks on its second runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from snowcontact import RutMemory, SnowCover, VehicleSetup, obstacle_scenario, simulate, vehicle
from snowcontact.recording import save_recording
from snowcontact.studies import Measure, experiment_main, save_figure, save_run
from snowcontact.vehicles import HalfCar

STUDY = "S8"
STUDY_DIR = "s8_rut_memory"
SPEED_KMH = 16.0
REPORT_SETUP = VehicleSetup.as_in_report()
"""Point tyre, vertical force, constant speed: the rut memory alone changes between the runs."""
ASSUMPTION = (
    "lgp 13.8 kPa half-car, bump 3 at 16 km/h, 30.5 cm of 0.25 g/cm^3 snow, CRREL final density, envelope profile; "
    "point tyre, vertical force, constant speed"
)


def simulate_study(quick: bool) -> dict:
    run_out = 1.0 if quick else 3.0

    def scenario(memory):
        snow = SnowCover(0.305, 0.25, memory=memory)
        return obstacle_scenario(vehicle("lgp"), "bump3", SPEED_KMH, 1.0, run_out, snow=snow, profile="envelope")

    elastic = scenario("elastic")
    plastic = scenario("plastic")
    wheelbase = HalfCar.from_front_corner(vehicle("lgp")).wheelbase_m
    rut = RutMemory(-wheelbase - 1.0, plastic.distance_m + wheelbase + 1.0)  # the rear wheel runs a wheelbase on
    runs = {
        "elastic": simulate(elastic, "half-mujoco", setup=REPORT_SETUP),
        "plastic": simulate(plastic, "half-mujoco", rut=rut, setup=REPORT_SETUP),
    }
    runs["plastic_second_pass"] = simulate(plastic, "half-mujoco", rut=rut, setup=REPORT_SETUP)
    return runs


def plot(folder: Path, runs: dict) -> None:
    figure, (sinkage, force) = plt.subplots(2, 1, figsize=(8, 7))
    for label, result in runs.items():
        for wheel, series in result.wheels.items():
            sinkage.plot(series["x_m"], series["sinkage_m"] * 100, label=f"{label} {wheel}")
            force.plot(series["x_m"], series["normal_force_n"], label=f"{label} {wheel}")
    sinkage.set(ylabel="Sinkage (cm)", title="Rut memory: half-car on snow, elastic vs plastic, two passes")
    force.set(xlabel="Position along the track (m)", ylabel="Normal force (N)")
    sinkage.legend(fontsize=7)
    save_figure(figure, folder / "rut_memory.png")


def run(folder: Path, quick: bool = False) -> list[Measure]:
    runs = simulate_study(quick)
    files = {label: save_run(folder, label, result) for label, result in runs.items()}
    plot(folder, runs)
    save_recording(folder / "s8_rut_memory.rrd", runs, scene_run="plastic")
    measures = []
    for label, file in files.items():
        for wheel in ("front", "rear"):
            measures += [
                Measure(
                    STUDY,
                    f"{label}: {wheel} max sinkage",
                    "m",
                    "max",
                    ((file, f"{wheel}_sinkage_m"),),
                    assumptions=ASSUMPTION,
                ),
                Measure(
                    STUDY,
                    f"{label}: {wheel} normal force variation",
                    "N",
                    "ptp",
                    ((file, f"{wheel}_normal_force_n"),),
                    assumptions=ASSUMPTION,
                ),
            ]
        measures.append(
            Measure(
                STUDY,
                f"{label}: peak seat acceleration",
                "m/s^2",
                "max_abs",
                ((file, "body_accel_seat_mps2"),),
                assumptions=ASSUMPTION,
            )
        )
    measures.append(
        Measure(
            STUDY,
            "rear normal force variation, plastic vs elastic",
            "%",
            "reduction_percent",
            ((files["elastic"], "rear_normal_force_n"), (files["plastic"], "rear_normal_force_n")),
            assumptions=ASSUMPTION,
        )
    )
    return measures


if __name__ == "__main__":
    experiment_main(sys.modules[__name__], __doc__)
