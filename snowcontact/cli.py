"""``snowcontact``: command-line entry point.

Bad input prints one line naming the option, its value and the valid range,
and exits with status 2 (DEVELOPERS.md, "Errors").
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

from snowcontact.errors import ParameterError, SimulationDiverged, check_positive
from snowcontact.mujoco_sim import GROUND_CONTACTS, MUJOCO_MODELS, simulate_mujoco
from snowcontact.output import check_writable, write_csv
from snowcontact.params import FINAL_DENSITY_READINGS, SNOW_MEMORIES, VEHICLES, SnowCover, vehicle
from snowcontact.quarter_car import simulate_quarter_car, state_space
from snowcontact.ride import ABSORBED_POWER_LIMIT_W, SHOCK_LIMIT_G, crossing_metrics
from snowcontact.scenario import (
    DEFAULT_DT_S,
    TIRE_CONTACTS,
    Scenario,
    chirp_scenario,
    obstacle_scenario,
    road_scenario,
)
from snowcontact.snow import WongSnowLaw
from snowcontact.terrain import OBSTACLES, PROFILE_MODES

MODELS = ("quarter", *MUJOCO_MODELS)
REPORT_TEST_DENSITY_GCC = 0.25
"""The test day's density is not in the report; its simulation density is used (model-notes 5)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block) and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_snow_options(parser: argparse.ArgumentParser, depth_default: float) -> None:
    parser.add_argument(
        "--snow-depth-m",
        type=float,
        default=depth_default,
        metavar="H",
        help=f"snow depth, m; 0 = bare ground (default {depth_default})",
    )
    parser.add_argument(
        "--snow-density-gcc",
        type=float,
        default=REPORT_TEST_DENSITY_GCC,
        metavar="RHO",
        help="initial snow density, g/cm^3 (default 0.25, the report's)",
    )
    parser.add_argument(
        "--final-density",
        choices=FINAL_DENSITY_READINGS,
        default="literal",
        help="reading of the report's effective final density (default literal)",
    )


def _add_vehicle_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--vehicle", choices=tuple(VEHICLES), default="hmmwv", help="vehicle preset (default hmmwv)")
    parser.add_argument(
        "--ground-pressure-kpa",
        type=float,
        metavar="P",
        help="static ground pressure, kPa (default: the preset's, 55 or 13.8)",
    )


def _add_config_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", metavar="FILE.toml", help="read options from a TOML file (option = value); the command line wins"
    )


def _add_grid_options(parser: argparse.ArgumentParser, with_speed: bool = True) -> None:
    parser.add_argument(
        "--obstacle", default="bump1", help="list of obstacles: flat, bump1-3 or height_m:chord_m (default bump1)"
    )
    if with_speed:
        parser.add_argument("--speed-kmh", default="8", help="speeds, km/h: a,b,c or start:stop:step (default 8)")
    parser.add_argument("--snow-depth-m", default="0", help="snow depths, m (default 0)")
    parser.add_argument("--snow-density-gcc", default="0.25", help="snow densities, g/cm^3 (default 0.25)")
    parser.add_argument("--vehicle", default="hmmwv", help="vehicles: hmmwv, lgp (default hmmwv)")
    parser.add_argument("--model", default="quarter", help="models: quarter, quarter-mujoco, half-mujoco")
    parser.add_argument("--profile", choices=PROFILE_MODES, default="point", help="wheel-following profile")
    parser.add_argument("--snow-memory", choices=SNOW_MEMORIES, default="elastic", help="elastic or plastic snow")
    parser.add_argument("--final-density", choices=FINAL_DENSITY_READINGS, default="literal")
    parser.add_argument("--run-up-m", type=float, default=2.0, metavar="L", help="run-up to the bump, m (default 2)")
    parser.add_argument("--run-out-m", type=float, default=3.0, metavar="L", help="run-out after it, m (default 3)")
    parser.add_argument("--dt-s", type=float, default=DEFAULT_DT_S, metavar="DT", help="integration step, s")


def _grid(args: argparse.Namespace, speeds: list[float]):
    from snowcontact.sweep import SweepOptions, build_grid, parse_names, parse_numbers

    options = SweepOptions(args.profile, args.snow_memory, args.final_density, args.run_up_m, args.run_out_m, args.dt_s)
    cases = build_grid(
        parse_names("obstacle", args.obstacle),
        speeds,
        parse_numbers("snow_depth_m", args.snow_depth_m),
        parse_numbers("snow_density_gcc", args.snow_density_gcc),
        parse_names("vehicle", args.vehicle),
        parse_names("model", args.model),
        options,
    )
    return cases, options


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="snowcontact", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = commands.add_parser("run", help="simulate one run and write a CSV")
    _add_config_option(run)
    run.add_argument("--model", choices=MODELS, default="quarter", help="vehicle model (default quarter)")
    _add_vehicle_options(run)
    run.add_argument(
        "--obstacle",
        choices=("flat", *OBSTACLES),
        help="ground obstacle, report table 1 (default bump1; not with --chirp)",
    )
    run.add_argument(
        "--speed-kmh",
        type=float,
        metavar="V",
        help="forward speed, km/h (default: the report's test speed of the bump, "
        "8 for bumps 1-2, 16 for bump 3; 8 for flat and chirp)",
    )
    run.add_argument(
        "--run-up-m",
        type=float,
        default=5.0,
        metavar="L",
        help="distance from the start to the bump's leading edge, m (default 5)",
    )
    run.add_argument(
        "--run-out-m",
        type=float,
        default=5.0,
        metavar="L",
        help="distance after the bump's trailing edge, m (default 5)",
    )
    run.add_argument(
        "--chirp", action="store_true", help="replace the obstacle by the report's chirp ground input in time"
    )
    run.add_argument(
        "--iso-road",
        choices=tuple("ABCDEFGH"),
        metavar="CLASS",
        help="replace the obstacle by a random ISO 8608 road of class A-H (seeded)",
    )
    run.add_argument("--road-length-m", type=float, default=100.0, metavar="L", help="ISO road length, m (default 100)")
    run.add_argument("--road-seed", type=int, default=0, metavar="N", help="ISO road random seed (default 0)")
    run.add_argument(
        "--chirp-f0-hz", type=float, default=0.0, metavar="F", help="chirp start frequency, Hz (default 0)"
    )
    run.add_argument(
        "--chirp-f1-hz", type=float, default=15.0, metavar="F", help="chirp end frequency, Hz (default 15)"
    )
    run.add_argument("--chirp-duration-s", type=float, default=60.0, metavar="T", help="chirp duration, s (default 60)")
    run.add_argument(
        "--chirp-amplitude-m",
        type=float,
        default=0.0254,
        metavar="A",
        help="chirp amplitude, m (default 0.0254)",
    )
    _add_snow_options(run, depth_default=0.0)
    run.add_argument(
        "--snow-memory",
        choices=SNOW_MEMORIES,
        default="elastic",
        help="elastic: the report's memoryless law; plastic: ruts stay (default elastic)",
    )
    run.add_argument(
        "--profile",
        choices=PROFILE_MODES,
        default="point",
        help="wheel-following profile (default point, the report's quarter-car)",
    )
    run.add_argument(
        "--tire-contact",
        choices=TIRE_CONTACTS,
        default="unilateral",
        help="unilateral: the tyre cannot pull (default); bilateral: the report's linear spring",
    )
    run.add_argument(
        "--ground-contact",
        choices=GROUND_CONTACTS,
        default="wong",
        help="MuJoCo models: wong (snow-law callback, default) or native (MuJoCo contact, bare ground only)",
    )
    run.add_argument(
        "--dt-s",
        type=float,
        default=DEFAULT_DT_S,
        metavar="DT",
        help=f"integration step, s (default {DEFAULT_DT_S})",
    )
    run.add_argument("--out", metavar="FILE.csv", help="write the time series to this CSV file")
    run.add_argument("--rrd", metavar="FILE.rrd", help="write a rerun recording (open it with `rerun FILE.rrd`)")
    run.add_argument(
        "--compare-analytic",
        action="store_true",
        help="MuJoCo models: also run the analytic quarter-car and log it beside (with --rrd)",
    )

    describe = commands.add_parser("describe", help="print a vehicle's derived quantities")
    _add_vehicle_options(describe)
    _add_snow_options(describe, depth_default=0.145)

    reproduce = commands.add_parser("reproduce", help="run every study of experiments/ and write a summary")
    reproduce.add_argument("--out", default="out", metavar="DIR", help="output folder (default out/)")
    reproduce.add_argument("--quick", action="store_true", help="shorter runs and fewer cases (under a minute)")

    sweep = commands.add_parser("sweep", help="run a grid of scenarios in parallel (resumable)")
    _add_config_option(sweep)
    _add_grid_options(sweep)
    sweep.add_argument("--out", required=True, metavar="FILE", help="output table: .csv or .parquet")
    sweep.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="local worker processes (default: one per core)",
    )
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="send the sweep to a Dask distributed scheduler instead")

    limit = commands.add_parser("speed-limit", help="highest speed keeping the seat shock under a limit")
    _add_config_option(limit)
    _add_grid_options(limit, with_speed=False)
    limit.add_argument(
        "--accel-limit-g",
        type=float,
        default=SHOCK_LIMIT_G,
        metavar="G",
        help=f"seat shock limit after the 30 Hz low-pass, g (default {SHOCK_LIMIT_G:g}, NRMM)",
    )
    limit.add_argument("--require-contact", action="store_true", help="also require that the wheels keep contact")
    limit.add_argument(
        "--min-speed-kmh", type=float, default=1.0, metavar="V", help="lowest speed searched (default 1)"
    )
    limit.add_argument(
        "--max-speed-kmh", type=float, default=60.0, metavar="V", help="highest speed searched (default 60)"
    )
    limit.add_argument("--out", metavar="FILE.csv", help="write the table to this CSV file")

    bench = commands.add_parser("bench", help="benchmarks: speed ratios measured side by side")
    bench.add_argument("--quick", action="store_true", help="smaller sizes (about ten seconds)")
    bench.add_argument("--json", metavar="FILE", help="also write the results as JSON")

    commands.add_parser("generate-models", help="regenerate models/ (MJCF, meshes, READMEs) from the presets")
    return parser


def _scenario(args: argparse.Namespace) -> Scenario:
    corner = vehicle(args.vehicle, args.ground_pressure_kpa)
    snow = SnowCover(args.snow_depth_m, args.snow_density_gcc, args.final_density, args.snow_memory)
    options = dict(snow=snow, profile=args.profile, tire_contact=args.tire_contact, dt_s=args.dt_s)
    if args.iso_road is not None:
        return road_scenario(corner, args.iso_road, args.road_length_m, args.road_seed, args.speed_kmh, **options)
    if args.chirp:
        return chirp_scenario(
            corner,
            args.chirp_amplitude_m,
            args.chirp_f0_hz,
            args.chirp_f1_hz,
            args.chirp_duration_s,
            args.speed_kmh,
            **options,
        )
    return obstacle_scenario(corner, args.obstacle, args.speed_kmh, args.run_up_m, args.run_out_m, **options)


def _summary(args: argparse.Namespace, scenario: Scenario, result) -> str:
    ground = "chirp ground input" if args.chirp else args.obstacle
    if args.iso_road is not None:
        ground = f"ISO 8608 class {args.iso_road} road ({args.road_length_m:g} m, seed {args.road_seed})"
    if scenario.snow.is_bare:
        cover = "bare ground"
    else:
        cover = (
            f"{scenario.snow.depth_m:g} m of {scenario.snow.density_gcc:g} g/cm^3 snow "
            f"({scenario.snow.memory}, {scenario.snow.final_density} final density)"
        )
    contact = f", {args.ground_contact} contact" if args.model in MUJOCO_MODELS else ""
    parts = []
    for wheel, series in result.wheels.items():
        label = f"{wheel} " if len(result.wheels) > 1 else ""
        force = series["normal_force_n"]
        lift_off = ", the tyre pulled on the ground" if force.min() < 0.0 else ""
        lift_off = lift_off or (", the wheel left the ground" if force.min() == 0.0 else "")
        parts.append(
            f"{label}normal force variation {np.ptp(force):.1f} N (min {force.min():.1f} N{lift_off}), "
            f"{label}max rut depth {series['sinkage_m'].max() * 100:.2f} cm"
        )
    where = "seat" if args.model == "half-mujoco" else "body"
    accel = result.seat_accel_mps2
    ride = crossing_metrics(result)
    return (
        f"{args.model} {args.vehicle} ({scenario.corner.static_ground_pressure_pa / 1e3:.4g} kPa) over "
        f"{ground} at {scenario.speed_kmh:g} km/h on {cover}, {scenario.profile} profile, "
        f"{scenario.tire_contact} tyre{contact}: " + "; ".join(parts) + f"; peak {where} acceleration "
        f"{np.max(np.abs(accel)):.3f} m/s^2, {where} acceleration variation {np.ptp(accel):.3f} m/s^2, "
        f"NRMM shock (30 Hz low-pass) {ride.peak_body_accel_g:.3f} g (limit {SHOCK_LIMIT_G:g} g), "
        f"absorbed power {ride.absorbed_power_w:.2f} W (limit {ABSORBED_POWER_LIMIT_W:g} W), "
        f"ISO 2631-1 Wk r.m.s. {ride.weighted_rms_accel_mps2:.3f} m/s^2."
    )


def _run(args: argparse.Namespace) -> None:
    for name in ("out", "rrd"):
        if getattr(args, name) is not None:
            check_writable(name, getattr(args, name))
    if args.compare_analytic and args.model == "quarter":
        raise ParameterError("compare_analytic", True, "only with --model quarter-mujoco or half-mujoco")
    if args.out is not None and args.rrd is not None and os.path.abspath(args.out) == os.path.abspath(args.rrd):
        raise ParameterError("rrd", args.rrd, "a different file from --out")
    if args.chirp and args.obstacle is not None:
        raise ParameterError("obstacle", args.obstacle, "no obstacle with --chirp (the chirp is the ground input)")
    if args.iso_road is not None and (args.chirp or args.obstacle is not None):
        raise ParameterError("iso_road", args.iso_road, "alone: not with --chirp or --obstacle")
    if args.obstacle is None:
        args.obstacle = "bump1"
    scenario = _scenario(args)
    if args.model == "quarter":
        if args.ground_contact != "wong":
            raise ParameterError("ground_contact", args.ground_contact, "wong for --model quarter")
        result = simulate_quarter_car(scenario)
    else:
        result = simulate_mujoco(scenario, args.model, args.ground_contact)
    if args.out is not None:
        write_csv(args.out, result.columns())
    runs = {"mujoco" if args.model in MUJOCO_MODELS else "analytic": result}
    if args.compare_analytic:
        runs["analytic"] = simulate_quarter_car(scenario)
    if args.rrd is not None:
        from snowcontact.recording import save_recording

        save_recording(args.rrd, runs)
    print(_summary(args, scenario, result))
    if args.compare_analytic:
        analytic = runs["analytic"]
        front = result.wheels["front"]["normal_force_n"]
        count = min(front.size, analytic.normal_force_n.size)
        difference = front[:count] - analytic.normal_force_n[:count]
        nrmse = np.sqrt(np.mean(difference**2)) / np.ptp(analytic.normal_force_n)
        print(
            f"analytic quarter-car: normal force variation {np.ptp(analytic.normal_force_n):.1f} N, "
            f"peak body acceleration {np.max(np.abs(analytic.body_accel_mps2)):.3f} m/s^2; "
            f"front normal force NRMSE against it {nrmse * 100:.2f} % of its range"
        )
    if args.out is not None:
        print(f"wrote {len(result.time_s)} rows to {args.out}")
    if args.rrd is not None:
        print(f"wrote recording {args.rrd} (open with: rerun {args.rrd})")


def _describe(args: argparse.Namespace) -> None:
    corner = vehicle(args.vehicle, args.ground_pressure_kpa)
    snow = SnowCover(args.snow_depth_m, args.snow_density_gcc, args.final_density)
    law = WongSnowLaw.for_corner(snow, corner)
    eigenvalues = np.linalg.eigvals(state_space(corner)[0])
    modes = sorted({round(abs(v.imag) / (2 * math.pi), 6) for v in eigenvalues if v.imag > 0})
    damping = sorted(-v.real / abs(v) for v in eigenvalues if v.imag > 0)
    pressure_pa = corner.static_ground_pressure_pa
    rows = [
        ("sprung mass m_s", f"{corner.sprung_mass_kg:.1f} kg"),
        ("unsprung mass m_u", f"{corner.unsprung_mass_kg:.1f} kg"),
        ("static wheel load", f"{corner.static_load_n:.0f} N"),
        ("body frequency sqrt(k_s/m_s)/2pi", f"{corner.sprung_frequency_hz:.3f} Hz"),
        ("wheel frequency sqrt(k_u/m_u)/2pi", f"{corner.unsprung_frequency_hz:.3f} Hz"),
        ("coupled damped modes (eq. 1 eigenvalues)", ", ".join(f"{f:.3f} Hz" for f in modes)),
        ("coupled modal damping ratios", ", ".join(f"{z:.3f}" for z in damping)),
        ("body damping ratio c_s/(2 sqrt(k_s m_s))", f"{corner.body_damping_ratio:.3f}"),
        ("wheel-hop damping ratio c_s/(2 sqrt((k_s+k_u) m_u))", f"{corner.wheel_hop_damping_ratio:.3f}"),
        ("static tyre deflection (m_s+m_u) g / k_u", f"{corner.static_tire_deflection_m * 100:.2f} cm"),
        ("contact area A_c", f"{corner.contact_area_m2:.4f} m^2"),
        ("static ground pressure", f"{pressure_pa / 1e3:.2f} kPa"),
        (
            "snow",
            f"{snow.depth_m:g} m at {snow.density_gcc:g} g/cm^3, {snow.final_density} final density "
            f"{snow.effective_final_density_gcc(corner.tire_width_m):.4g} g/cm^3",
        ),
        ("snow strength P_w = C_r rho_0", f"{law.strength_pa / 1e3:.3f} kPa"),
        ("max sinkage z_w", f"{law.max_sinkage_m * 100:.2f} cm"),
        ("static sinkage", f"{float(law.sinkage_at_pressure_m(pressure_pa)) * 100:.2f} cm"),
    ]
    width = max(len(name) for name, _ in rows)
    print(f"{args.vehicle}:")
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")


def _sweep(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from snowcontact.sweep import parse_numbers, run_sweep

    out = check_writable("out", args.out)
    if out.suffix not in (".csv", ".parquet"):
        raise ParameterError("out", args.out, "a .csv or .parquet file")
    if args.workers < 1:
        raise ParameterError("workers", args.workers, ">= 1")
    cases, options = _grid(args, parse_numbers("speed_kmh", args.speed_kmh))

    def progress(total: int, done: int):
        return tqdm(total=total, initial=done, desc="scenarios", unit="scenario", smoothing=0.1)

    rows = run_sweep(cases, options, out, workers=args.workers, scheduler=args.scheduler, progress=progress)
    print(f"wrote {len(rows)} scenarios to {out}")


def _speed_limit(args: argparse.Namespace) -> None:
    from pathlib import Path

    from tqdm import tqdm

    from snowcontact.planner import speed_limit
    from snowcontact.sweep import write_rows

    if args.out is not None:
        check_writable("out", args.out)
    check_positive("accel_limit_g", args.accel_limit_g)
    check_positive("min_speed_kmh", args.min_speed_kmh)
    check_positive("max_speed_kmh", args.max_speed_kmh)
    if args.max_speed_kmh <= args.min_speed_kmh:
        raise ParameterError("max_speed_kmh", args.max_speed_kmh, f"> --min-speed-kmh = {args.min_speed_kmh:g}")
    cases, options = _grid(args, [args.min_speed_kmh])
    rows = []
    for case in tqdm(cases, desc="cases", unit="case"):
        result = speed_limit(
            case, options, args.accel_limit_g, args.require_contact, args.min_speed_kmh, args.max_speed_kmh
        )
        rows.append(
            {
                "obstacle": case.obstacle,
                "vehicle": case.vehicle,
                "model": case.model,
                "snow_depth_m": case.snow_depth_m,
                "snow_density_gcc": case.snow_density_gcc,
                "speed_limit_kmh": result.speed_limit_kmh if result.acceptable else 0.0,
                "acceptable": result.acceptable,
                "limited_by": result.limited_by,
                "peak_seat_accel_g": result.metrics.peak_body_accel_g,
                "min_normal_force_n": result.metrics.min_normal_force_n,
            }
        )
    contact = " with the wheels on the ground" if args.require_contact else ""
    print(f"speed limits for a seat shock under {args.accel_limit_g:g} g{contact}:")
    for row in rows:
        print(
            f"  {row['obstacle']:>10} {row['vehicle']:>6} {row['model']:>14} snow {row['snow_depth_m']:.3f} m "
            f"{row['snow_density_gcc']:.3f} g/cm^3: {row['speed_limit_kmh']:6.2f} km/h "
            f"({row['limited_by']}; peak seat {row['peak_seat_accel_g']:.2f} g)"
        )
    if args.out is not None:
        write_rows(Path(args.out), rows)
        print(f"wrote {args.out}")


def _reproduce(args: argparse.Namespace) -> None:
    from pathlib import Path

    from tqdm import tqdm

    from snowcontact import studies

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError("out", args.out, "a directory (existing or new)")
    check_writable("out", out / "summary.csv") if out.is_dir() else check_writable("out", out)
    rows = studies.reproduce(out, args.quick, progress=lambda items: tqdm(items, desc="studies", unit="study"))
    print(f"{len(rows)} results from {len({r.measure.study for r in rows})} studies: {out / 'summary.md'}")


def _bench(args: argparse.Namespace) -> None:
    import json
    from pathlib import Path

    from snowcontact import studies
    from snowcontact.output import atomic_path

    if args.json is not None:
        check_writable("json", args.json)
    benchmarks = studies.load_experiment(studies.EXPERIMENTS_DIR / "benchmarks.py")
    results = benchmarks.run_all(args.quick)
    if args.json is not None:
        with atomic_path(Path(args.json)) as temporary:
            temporary.write_text(json.dumps(results, indent=2))
        print(f"wrote {args.json}")


def _generate_models(args: argparse.Namespace) -> None:
    from snowcontact.mjcf import write_models

    for path in write_models():
        print(path)


def _option_name(parser: argparse.ArgumentParser, name: str) -> str:
    option = "--" + name.replace("_", "-")
    subparsers = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    known = {o for sub in subparsers for p in sub.choices.values() for a in p._actions for o in a.option_strings}
    return option if option in known else name


CONFIG_COMMANDS = ("run", "sweep", "speed-limit")


def expand_config(argv: list[str]) -> list[str]:
    """Replace ``--config FILE.toml`` by the options it holds, placed before the command line's own.

    The file holds ``option = value`` pairs named like the options (``speed_kmh = 8``
    or ``"speed-kmh" = 8``); options given on the command line win. The options
    then go through the same parsing and checks as typed ones.
    """
    import tomllib

    argv = [part for token in argv for part in (token.split("=", 1) if token.startswith("--config=") else [token])]
    if "--config" not in argv:
        return argv
    if argv.count("--config") > 1:
        raise ParameterError("config", argv.count("--config"), "one --config file")
    at = argv.index("--config")
    if at + 1 >= len(argv):
        raise ParameterError("config", None, "a TOML file path after --config")
    path = argv[at + 1]
    rest = argv[:at] + argv[at + 2 :]
    command = next((i for i, token in enumerate(rest) if token in CONFIG_COMMANDS), None)
    if command is None:
        raise ParameterError("config", path, "--config with one of the commands " + ", ".join(CONFIG_COMMANDS))
    try:
        with open(path, "rb") as handle:
            settings = tomllib.load(handle)
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ParameterError("config", path, f"a readable TOML file ({type(error).__name__})") from None
    options = {a.dest: a for a in build_parser()._subparsers._group_actions[0].choices[rest[command]]._actions}
    tokens = []
    for key, value in settings.items():
        dest = key.replace("-", "_")
        if dest not in options or dest in ("help", "config"):
            raise ParameterError("config", key, f"an option of `snowcontact {rest[command]}`")
        flag = options[dest].option_strings[0]
        if isinstance(value, bool):
            tokens += [flag] if value else []
        elif isinstance(value, list):
            tokens += [flag, ",".join(str(v) for v in value)]
        else:
            tokens += [flag, str(value)]
    return rest[: command + 1] + tokens + rest[command + 1 :]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        argv = expand_config(argv)
    except ParameterError as error:
        print(f"snowcontact: error: {error.message('--' + error.name)}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        commands = {
            "run": _run,
            "describe": _describe,
            "sweep": _sweep,
            "speed-limit": _speed_limit,
            "reproduce": _reproduce,
            "bench": _bench,
            "generate-models": _generate_models,
        }
        commands[args.command](args)
    except ParameterError as error:
        print(f"snowcontact: error: {error.message(_option_name(parser, error.name))}", file=sys.stderr)
        return 2
    except SimulationDiverged as error:
        print(f"snowcontact: error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
