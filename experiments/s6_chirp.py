"""S6: how does snow cover change the HMMWV's frequency response?

Report section 5, figs 21-23: a chirp ground input z = A sin(2 pi (f0 t +
(f1 - f0) t^2 / (2 T))) from 0 to 15 Hz over 60 s, A = 2.54 cm, bare against
30.5 cm of 0.25 g/cm^3 snow. Body-acceleration PSD by Welch's method (50 %
overlap, 1.25-14 Hz, 0.05 Hz resolution); attenuation in dB below 8 Hz and at
14 Hz; shift of the unsprung resonance, read as the report does from the PSD's
peak, with the report's linear (bilateral) tyre and with the unilateral one
(the bare wheel leaves the ground from about 8 Hz), and from the ground-to-wheel
transfer function, which the chirp's PSD ripple does not disturb. The report's
numbers are withheld (held-out checks).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from snowcontact import SnowCover, chirp_scenario, simulate, vehicle
from snowcontact.recording import save_recording
from snowcontact.studies import PSD_BAND_HZ, Measure, band_mask, experiment_main, save_figure, save_run, welch_psd

STUDY = "S6"
STUDY_DIR = "s6_chirp"
SNOW = SnowCover.as_in_report(0.305, 0.25)
FULL = {"duration_s": 60.0, "resolution_hz": 0.05}
QUICK = {"duration_s": 20.0, "resolution_hz": 0.25}
ASSUMPTION = (
    "HMMWV 55 kPa, chirp 0-15 Hz, 2.54 cm, point profile, the report's readings (literal final density, "
    "elastic snow), Hann windows"
)


def simulate_study(quick: bool) -> dict:
    """Runs ``bare``, ``snow`` (unilateral tyre) and ``bare_bilateral``, ``snow_bilateral`` (the report's)."""
    duration = (QUICK if quick else FULL)["duration_s"]
    return {
        cover + suffix: simulate(
            chirp_scenario(vehicle("hmmwv"), duration_s=duration, snow=snow, tire_contact=tire_contact)
        )
        for suffix, tire_contact in (("", "unilateral"), ("_bilateral", "bilateral"))
        for cover, snow in (("bare", SnowCover.as_in_report()), ("snow", SNOW))
    }


def plot(folder: Path, runs: dict, resolution_hz: float) -> None:
    figure, axis = plt.subplots(figsize=(9, 4))
    for cover in ("bare", "snow"):
        result = runs[cover]
        axis.plot(result.time_s, result.body["body_accel_mps2"], label=cover, linewidth=0.5)
    axis.set(
        xlabel="Time (s)",
        ylabel="Body acceleration (m/s$^2$)",
        title="Chirp profile (2.54 cm): predicted HMMWV body acceleration, snow (30.5 cm) / no snow",
    )
    axis.legend()
    save_figure(figure, folder / "body_accel_time.png")

    figure, axis = plt.subplots(figsize=(9, 4))
    for name, result in runs.items():
        frequency, psd = welch_psd(result.time_s, result.body["body_accel_mps2"], resolution_hz)
        band = band_mask(frequency, *PSD_BAND_HZ)
        label = name.replace("_bilateral", ", the report's bilateral tyre")
        # A cover keeps its colour; the bilateral tyre's line, thin and dashed over the wide unilateral one, lets
        # both be seen where they agree (the tyres differ only where the unilateral one lifts off).
        bilateral = "bilateral" in name
        style = (
            {"linestyle": "--", "linewidth": 1.0} if bilateral else {"linestyle": "-", "linewidth": 3.0, "alpha": 0.6}
        )
        color = "C1" if name.startswith("snow") else "C0"
        axis.plot(
            frequency[band], 10 * np.log10(psd[band]), color=color, label=label, zorder=3 if bilateral else 2, **style
        )
    axis.set(
        xlabel="Frequency (Hz)",
        ylabel="PSD (dB re 1 (m/s$^2$)$^2$/Hz)",
        title="Body-acceleration power spectral density (Welch, 50 % overlap)",
    )
    axis.legend()
    save_figure(figure, folder / "body_accel_psd.png")

    snow = runs["snow"]
    figure, axis = plt.subplots(figsize=(9, 4))
    axis.plot(snow.time_s, snow.front["ground_m"] * 100, "k", linewidth=0.5, label="ground")
    axis.plot(snow.time_s, (snow.front["surface_m"] - SNOW.depth_m) * 100, linewidth=0.5, label="rut - snow depth")
    axis.set(xlabel="Time (s)", ylabel="Height (cm)", title="Chirp ground and rut profiles: snow (30.5 cm)")
    axis.legend()
    save_figure(figure, folder / "rut_profile.png")


def run(folder: Path, quick: bool = False) -> list[Measure]:
    resolution = (QUICK if quick else FULL)["resolution_hz"]
    runs = simulate_study(quick)
    files = {cover: save_run(folder, cover, result) for cover, result in runs.items()}
    plot(folder, runs, resolution)
    save_recording(folder / "s6_chirp.rrd", {cover: runs[cover] for cover in ("snow", "bare")})
    psd_inputs = (
        (files["bare"], "time_s"),
        (files["bare"], "body_accel_mps2"),
        (files["snow"], "time_s"),
        (files["snow"], "body_accel_mps2"),
    )
    assumption = f"{ASSUMPTION}, {resolution:g} Hz resolution"
    return [
        Measure(
            STUDY,
            "body-acceleration PSD attenuation below 8 Hz (mean)",
            "dB",
            "attenuation_low_db",
            psd_inputs,
            (resolution,),
            assumptions=assumption,
        ),
        Measure(
            STUDY,
            "body-acceleration PSD attenuation at 14 Hz",
            "dB",
            "attenuation_14hz_db",
            psd_inputs,
            (resolution,),
            assumptions=assumption,
        ),
        Measure(
            STUDY,
            "unsprung resonance shift (snow - bare)",
            "Hz",
            "resonance_shift_hz",
            tuple((files[cover], c) for cover in ("bare", "snow") for c in ("time_s", "ground_m", "wheel_z_m")),
            (resolution,),
            assumptions=assumption + "; peak of the ground-to-wheel transfer function",
        ),
        *(
            Measure(
                STUDY,
                f"unsprung resonance shift from the body-acceleration PSD (snow - bare), {tyre} tyre",
                "Hz",
                "psd_resonance_shift_hz",
                tuple((files[cover + suffix], c) for cover in ("bare", "snow") for c in ("time_s", "body_accel_mps2")),
                (resolution,),
                assumptions=assumption + f"; PSD peak in 6-14 Hz as the report reads it, {tyre} tyre",
            )
            for suffix, tyre in (("_bilateral", "the report's bilateral linear"), ("", "unilateral"))
        ),
        Measure(
            STUDY,
            "unsprung resonance, bare",
            "Hz",
            "wheel_hop_frequency_hz",
            tuple((files["bare"], c) for c in ("time_s", "ground_m", "wheel_z_m")),
            (resolution,),
            assumptions=assumption + "; peak of the ground-to-wheel transfer function",
        ),
        Measure(
            STUDY,
            "rut profile variation (compacted surface)",
            "m",
            "ptp",
            ((files["snow"], "surface_m"),),
            assumptions=assumption,
        ),
    ]


if __name__ == "__main__":
    experiment_main(sys.modules[__name__], __doc__)
