"""``snowcontact``: command-line entry point.

It only parses and calls: ``run``, ``sweep`` and ``speed-limit`` take their run
options from one table, ``run_spec.RunSpec`` (lists in ``sweep`` and
``speed-limit`` where the table says so). Bad input prints one line naming the
option, its value and the valid range, and exits with status 2
(DEVELOPERS.md, "Errors").
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
import typing
from pathlib import Path

import numpy as np

from snowcontact.errors import ParameterError, SimulationDiverged, check_choice, check_workers
from snowcontact.models import MODELS
from snowcontact.output import ColumnWriter, check_output, check_output_folder, interruptible, write_rows
from snowcontact.planner import DEFAULT_MAX_SPEED_KMH, DEFAULT_MIN_SPEED_KMH
from snowcontact.quarter_car import describe_corner
from snowcontact.result import Result, nrmse
from snowcontact.ride import ABSORBED_POWER_LIMIT_W, SHOCK_LIMIT_G, RunTally
from snowcontact.run_spec import SWEEP_FIELDS, RunSpec
from snowcontact.runs import (
    check_passes,
    check_recorded_passes,
    lane_field,
    recorded_frame_interval_s,
    recorded_run,
    simulate,
    simulate_passes,
)
from snowcontact.snow import FINAL_DENSITY_READINGS, SnowCover
from snowcontact.summary import run_summary
from snowcontact.sweep import SweepInterrupted, SweepWorkerFailed
from snowcontact.validity import cover_warnings, validity_warnings
from snowcontact.vehicles import vehicle

TABLE_OUTPUTS = (".csv", ".parquet")
"""What runs, sweeps and speed limits write: the extension picks the format."""
DESCRIBE_FIELDS = ("vehicle", "ground_pressure_kpa", "snow_depth_m", "snow_density_gcc", "final_density")
SPEC_TYPES = typing.get_type_hints(RunSpec)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block) and exit status 2."""

    def error(self, message: str):
        command = self.prog.removeprefix("snowcontact").strip()
        self.exit(2, f"snowcontact: error: {message}{f' (snowcontact {command} --help)' if command else ''}\n")


def _base_type(hint) -> type:
    """float for ``float | None``, str for a ``Literal`` of names, and so on."""
    if typing.get_origin(hint) is typing.Literal:
        return str
    arguments = [arg for arg in typing.get_args(hint) if arg is not type(None)]
    return _base_type(arguments[0]) if arguments else hint


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


class _Command:
    """One subcommand: its parser and the type of each option (what a config file may set)."""

    def __init__(self, commands, name: str, help_text: str, lists: bool = False) -> None:
        self.name, self.lists = name, lists
        self.parser = commands.add_parser(name, help=help_text, description=help_text)
        self.types: dict[str, type] = {}
        self.choices: dict[str, tuple] = {}

    def add(self, name: str, kind: type, default=None, help_text: str = "", metavar=None, choices=None, **extra):
        self.types[name] = kind
        if choices is not None:
            self.choices[name] = tuple(choices)
        if kind is bool:
            self.parser.add_argument(_flag(name), action="store_true", help=help_text)
            return
        shown = f" (default {default})" if default is not None and "default" not in help_text else ""
        self.parser.add_argument(
            _flag(name),
            type=kind,
            default=default,
            metavar=metavar,
            choices=choices,
            help=help_text + shown,
            **extra,
        )

    def add_spec(self, names=None) -> None:
        """The run options of ``RunSpec`` (all, or ``names``)."""
        for spec_field in dataclasses.fields(RunSpec):
            if names is not None and spec_field.name not in names:
                continue
            meta, kind = spec_field.metadata, _base_type(SPEC_TYPES[spec_field.name])
            if self.lists and meta["sweep"]:
                self.types[spec_field.name] = list
                default = spec_field.default
                self.parser.add_argument(
                    _flag(spec_field.name),
                    metavar="LIST",
                    help=f"{meta['help']}; a list a,b,c or start:stop:step"
                    + (f" (default {default})" if default is not None else ""),
                )
                continue
            self.add(spec_field.name, kind, spec_field.default, meta["help"], meta["metavar"], meta["choices"])

    def apply_config(self, path: str) -> None:
        """Set option defaults from a TOML file (``option = value``; the command line wins)."""
        import tomllib

        try:
            with open(path, "rb") as handle:
                settings = tomllib.load(handle)
        except OSError as error:
            raise ParameterError("config", path, f"a readable TOML file ({error.strerror})") from None
        except UnicodeDecodeError:
            raise ParameterError("config", path, "a TOML file in UTF-8, TOML's encoding") from None
        except tomllib.TOMLDecodeError as error:
            raise ParameterError("config", path, f"a valid TOML file ({error})") from None
        defaults, keys = {}, {}
        for key, value in settings.items():
            name = key.replace("-", "_")
            settable = sorted(set(self.types) - {"config"})
            if name not in settable:
                raise ParameterError(
                    f"{path}: {key}", value, f"an option of `snowcontact {self.name}`: " + ", ".join(settable)
                )
            if name in keys:  # speed_kmh and speed-kmh: TOML sees two keys, the command one option
                raise ParameterError(f"{path}: {key}", value, f"set once (also set as {keys[name]})")
            keys[name] = key
            defaults[name] = _config_value(path, key, value, self.types[name], self.choices.get(name))
        self.parser.set_defaults(**defaults)


def _config_value(path: str, key: str, value, kind: type, choices: tuple | None = None):
    """A config value checked against its option's type and choices; lists as the command line writes them."""
    names = {float: "a number", int: "an integer", str: "a string", bool: "true or false", list: "a value or a list"}
    if kind is list:
        items = value if isinstance(value, list) else [value]
        if not items or not all(isinstance(v, int | float | str) and not isinstance(v, bool) for v in items):
            raise ParameterError(f"{path}: {key}", value, "a number, a string or a list of them")
        return ",".join(str(v) for v in items)
    good = isinstance(value, kind) and (kind is bool or not isinstance(value, bool))
    if kind is float:
        good = isinstance(value, int | float) and not isinstance(value, bool)
    if not good:
        raise ParameterError(f"{path}: {key}", value, names[kind])
    if choices is not None and value not in choices:
        raise ParameterError(f"{path}: {key}", value, "one of " + ", ".join(choices))
    return value


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, _Command]]:
    parser = _Parser(prog="snowcontact", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    table: dict[str, _Command] = {}

    run = table["run"] = _Command(commands, "run", "simulate one run and write a CSV")
    run.add("config", str, help_text="read options from a TOML file (option = value); the command line wins")
    run.add_spec()
    run.add("out", str, help_text="write the time series to this file (.csv or .parquet)", metavar="FILE")
    run.add(
        "decimate",
        int,
        1,
        "write every N-th step to --out (long runs; the summary and ride measures use every step)",
        "N",
    )
    run.add(
        "passes",
        int,
        1,
        "drive the stretch N times over the same (plastic) snow, a vehicle after the other: the table gets a pass "
        "column, the summary a line per pass",
        "N",
    )
    run.add(
        "convoy_offset_m",
        float,
        0.0,
        "with --passes: each vehicle this far to the left of the one before, m (a tyre width or more: virgin snow)",
        "Y",
    )
    run.add("rrd", str, help_text="write a rerun recording (open it with `rerun FILE.rrd`)", metavar="FILE.rrd")
    run.add("spawn", bool, help_text="stream the recording to a rerun viewer started for it")
    run.add("quiet", bool, help_text="no progress bar")
    run.add("compare_analytic", bool, help_text="MuJoCo models: also run the analytic quarter-car and log it beside")

    describe = table["describe"] = _Command(commands, "describe", "print a vehicle's derived quantities")
    describe.add_spec(DESCRIBE_FIELDS)

    reproduce = table["reproduce"] = _Command(commands, "reproduce", "run every study and write a summary")
    reproduce.add("out", str, "out", "output folder", "DIR")
    reproduce.add("quick", bool, help_text="shorter runs and fewer cases (under a minute)")
    reproduce.add("quiet", bool, help_text="no progress bar")

    sweep = table["sweep"] = _Command(commands, "sweep", "run a grid of scenarios in parallel (resumable)", True)
    sweep.add("config", str, help_text="read options from a TOML file (option = value); the command line wins")
    sweep.add_spec()
    sweep.add("out", str, help_text="output table: .csv or .parquet (required)", metavar="FILE")
    sweep.add("workers", int, os.cpu_count() or 1, "local worker processes (default: one per core)", "N")
    sweep.add("scheduler", str, help_text="send the sweep to a Dask distributed scheduler instead", metavar="ADDRESS")
    sweep.add("quiet", bool, help_text="no progress bar")

    limit = table["speed-limit"] = _Command(
        commands, "speed-limit", "highest speed keeping the seat shock under a limit", True
    )
    limit.add("config", str, help_text="read options from a TOML file (option = value); the command line wins")
    limit.add_spec([name for name in (f.name for f in dataclasses.fields(RunSpec)) if name != "speed_kmh"])
    limit.add("accel_limit_g", float, SHOCK_LIMIT_G, "seat shock limit after the 30 Hz low-pass, g (NRMM)", "G")
    limit.add(
        "absorbed_power_limit_w",
        float,
        ABSORBED_POWER_LIMIT_W,
        "absorbed power limit at the seat on roads, W (NRMM)",
        "W",
    )
    limit.add("require_contact", bool, help_text="also require that the wheels keep contact")
    limit.add("min_speed_kmh", float, DEFAULT_MIN_SPEED_KMH, "lowest speed searched, km/h", "V")
    limit.add("max_speed_kmh", float, DEFAULT_MAX_SPEED_KMH, "highest speed searched, km/h", "V")
    limit.add("out", str, help_text="write the table to this file (.csv or .parquet)", metavar="FILE")
    limit.add("quiet", bool, help_text="no progress bar")

    mobility = table["mobility"] = _Command(
        commands, "mobility", "deepest level snow a vehicle crosses, what stops it beyond, its resistance by depth"
    )
    mobility.add("vehicles", str, "hmmwv,lgp", "vehicle presets, a list a,b (default hmmwv,lgp)", "NAMES")
    mobility.add(
        "densities_gcc", str, "0.1,0.2,0.3,0.4", "initial snow densities, g/cm^3, a list (default 0.1-0.4)", "RHO"
    )
    mobility.add("speed_kmh", float, 8.0, "speed the vehicle must hold, km/h (default 8)", "V")
    mobility.add(
        "model",
        str,
        "half-mujoco",
        "MuJoCo vehicle model (default half-mujoco)",
        choices=("quarter-mujoco", "half-mujoco", "full-mujoco"),
    )
    mobility.add(
        "tire_model",
        str,
        "radial",
        "radial (default), or point: the report's point tyre, which alone feels the preset's ground pressure",
        choices=("radial", "point"),
    )
    mobility.add(
        "final_density",
        str,
        "crrel",
        "the snow's final density reading, as for run: crrel (default, CRREL 95-7's table), crrel-eq7 (its eq. 7 "
        "fit), literal or alternative (the report's eq. 6)",
        choices=FINAL_DENSITY_READINGS,
    )
    mobility.add("max_depth_m", float, 2.0, "deepest snow searched, m (default 2)", "H")
    mobility.add("scan_step_m", float, 0.2, "depth step of the scan before the bisection, m (default 0.2)", "H")
    mobility.add("resolution_m", float, 0.05, "depth resolution of the limit, m (default 0.05)", "H")
    mobility.add("out", str, help_text="write a row per run to this table (.csv or .parquet)", metavar="FILE")
    mobility.add("plot", str, help_text="draw the resistance coefficient by depth to this PNG", metavar="FILE.png")
    mobility.add("workers", int, os.cpu_count() or 1, "local worker processes (default: one per core)", "N")
    mobility.add("quiet", bool, help_text="no progress bar")

    bench = table["bench"] = _Command(commands, "bench", "benchmarks: speed ratios measured side by side")
    bench.add("quick", bool, help_text="smaller sizes (about two minutes)")
    bench.add("only", str, help_text="run only these benchmarks, a list a,b,c (default: all)", metavar="NAMES")
    bench.add("json", str, help_text="also write the results as JSON", metavar="FILE")
    bench.add(
        "sweep_10000",
        bool,
        help_text="also run the real 10,000-crossing half-car sweep (the report's setup) on 2 workers first, "
        "against its physical limit measured in the same run (several minutes)",
    )

    models = table["generate-models"] = _Command(
        commands, "generate-models", "regenerate the MJCF models (MJCF, meshes, READMEs) from the presets"
    )
    models.add("out", str, help_text="folder to write them to (default: models/ of the source tree)", metavar="DIR")
    return parser, table


def _spec(args: argparse.Namespace) -> RunSpec:
    return RunSpec(**{f.name: getattr(args, f.name) for f in dataclasses.fields(RunSpec) if hasattr(args, f.name)})


def _grid(args: argparse.Namespace) -> list[RunSpec]:
    """The specs of a sweep or speed-limit: lists for the sweepable options, the rest shared."""
    from snowcontact.sweep import build_grid, parse_names, parse_numbers

    scalars = {f.name: getattr(args, f.name) for f in dataclasses.fields(RunSpec) if f.name not in SWEEP_FIELDS}
    values = {}
    for name in SWEEP_FIELDS:
        text = getattr(args, name, None)
        if text is not None:
            kind = _base_type(SPEC_TYPES[name])
            values[name] = parse_numbers(name, text) if kind is float else parse_names(name, text)
    return build_grid(RunSpec(**scalars), values)


LONG_RUN_STEPS = 50_000
"""Runs of more steps than this show a progress bar (a few seconds of stepping or more)."""


@contextlib.contextmanager
def _progress_bar(quiet: bool, desc: str, unit: str, smallest: int = 0, leave: bool = True):
    """The one progress protocol, ``progress(done, total)``, drawn as a tqdm bar once ``total`` reaches
    ``smallest`` (``leave``: it stays when done); None when quiet."""
    if quiet:
        yield None
        return
    from tqdm import tqdm

    bar = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if total < smallest:
            return
        if bar is None:
            bar = tqdm(total=total, initial=done, desc=desc, unit=unit, unit_scale=unit == "steps", leave=leave)
        bar.update(done - bar.n)

    try:
        yield progress
    finally:
        if bar is not None:
            bar.close()


def _viewer_command() -> str:
    """How to start this environment's rerun viewer from the working directory."""
    from snowcontact.recording import viewer_path

    viewer = viewer_path()
    if viewer is None:
        return "rerun"
    relative = os.path.relpath(viewer)
    return relative if not relative.startswith("..") and os.sep in relative else viewer


def _warn(line: str) -> None:
    print(f"snowcontact: warning: {line}", file=sys.stderr)


def _spawn(runs: dict, scene_run: str | None = None) -> None:
    """--spawn: the recording streamed to a viewer; one warning line where none comes up (the run stands)."""
    from snowcontact.recording import ViewerUnavailable, spawn_recording

    try:
        spawn_recording(runs, scene_run)
    except ViewerUnavailable as error:
        _warn(f"the rerun viewer did not come up ({error}): the run's outputs stand; --rrd FILE.rrd keeps it")


def _inputs(args: argparse.Namespace) -> dict[str, str | None]:
    """The files a command reads, which it never writes over."""
    return {name: getattr(args, name, None) for name in ("terrain_file", "config")}


def _run(args: argparse.Namespace) -> None:
    if args.out is not None:
        check_output("out", args.out, TABLE_OUTPUTS, _inputs(args))
    if args.rrd is not None:
        check_output("rrd", args.rrd, (".rrd",), _inputs(args))
    if args.decimate < 1:
        raise ParameterError("decimate", args.decimate, "an integer >= 1")
    if args.spawn:
        from snowcontact.recording import check_viewer

        check_viewer("spawn")
    spec = _spec(args)
    if args.compare_analytic and not MODELS[spec.model].multibody:
        multibody = ", ".join(name for name, model in MODELS.items() if model.multibody)
        raise ParameterError("compare_analytic", True, f"only with --model {multibody}")
    if args.passes != 1 or args.convoy_offset_m != 0.0:
        _run_passes(args, spec)
        return
    # Recordings and the analytic comparison need the run held whole; a table and the summary do not: the blocks
    # are rated and written as they come, so a long route runs in constant memory.
    recorded = args.rrd is not None or args.spawn
    whole = recorded or args.compare_analytic
    run = spec.resolve("held" if whole else "streamed")
    if recorded:
        run, warning = recorded_run(run)
        if warning is not None:
            _warn(warning)
    blocks, tally, written = [], RunTally(), 0
    with contextlib.ExitStack() as stack:
        progress = stack.enter_context(_progress_bar(args.quiet, "simulating", "steps", LONG_RUN_STEPS, leave=False))
        writer = stack.enter_context(ColumnWriter(args.out)) if args.out is not None else None
        for block in run.blocks(progress):
            if writer is not None:
                # Every decimate-th row of the run, wherever the blocks begin.
                keep = (tally.rows + np.arange(block.time_s.size)) % args.decimate == 0
                writer.append({name: values[keep] for name, values in block.columns().items()})
                written += int(np.count_nonzero(keep))
            tally.add(block)
            if whole:
                blocks.append(block)
    ride = tally.metrics()
    warnings = validity_warnings(tally, ride)
    for warning in warnings:
        _warn(warning)
    if whole:
        result = Result.concatenate(blocks)
        runs = {"mujoco" if run.model.multibody else "analytic": result}
        if args.compare_analytic:
            runs["analytic"] = simulate(result.scenario)
        from snowcontact.recording import save_recording

        if args.rrd is not None:
            save_recording(args.rrd, runs)
        if args.spawn:
            _spawn(runs)
    print(run_summary(spec, tally, ride, warnings))
    if args.compare_analytic:
        analytic = runs["analytic"].front["normal_force_n"]
        error = nrmse(result.front["normal_force_n"], analytic)
        print(f"front normal force NRMSE against the analytic quarter-car: {error * 100:.2f} % of its range")
    if args.out is not None:
        print(f"wrote {written} rows to {args.out}")
    if args.rrd is not None:
        print(f"wrote recording {args.rrd} (open with: {_viewer_command()} {args.rrd})")


def _run_passes(args: argparse.Namespace, spec: RunSpec) -> None:
    """``run --passes N``: the passes one after the other, each rated, the table with a pass column."""
    if args.compare_analytic:
        raise ParameterError("compare_analytic", True, "unset with --passes")
    recorded = args.rrd is not None or args.spawn
    run = spec.resolve()
    check_passes(run.scenario, args.passes, args.convoy_offset_m)
    if recorded:
        option = "rrd" if args.rrd is not None else "spawn"
        check_recorded_passes(run, option, getattr(args, option))
    field = lane_field(run.scenario, spec.model, args.passes, args.convoy_offset_m)
    # The recording holds every pass's frames: they share its frame budget.
    frame_interval_s = recorded_frame_interval_s(run.scenario, field, args.passes) if recorded else None
    with _progress_bar(args.quiet, "passes", "pass", smallest=3) as progress:
        results = simulate_passes(
            run.scenario,
            spec.model,
            args.passes,
            args.convoy_offset_m,
            spec.ground_contact,
            setup=run.setup,
            frame_interval_s=frame_interval_s,
            field=field,
            progress=progress,
        )
    if recorded:
        from snowcontact.recording import save_recording

        # The 3D scene is the last pass's: its snow field holds the ruts of every pass before it.
        runs = {f"pass_{number}": result for number, result in enumerate(results, start=1)}
        if args.rrd is not None:
            save_recording(args.rrd, runs, scene_run=f"pass_{args.passes}")
        if args.spawn:
            _spawn(runs, scene_run=f"pass_{args.passes}")
    written = 0
    with ColumnWriter(args.out) if args.out is not None else contextlib.nullcontext() as writer:
        for number, result in enumerate(results, start=1):
            tally = RunTally.of(result)
            ride = tally.metrics()
            warnings = validity_warnings(tally, ride)
            for warning in warnings:
                _warn(f"pass {number}: {warning}")
            print(f"pass {number} of {args.passes}: " + run_summary(spec, tally, ride, warnings))
            if writer is not None:
                columns = {"pass": np.full(result.time_s.size, float(number)), **result.columns()}
                writer.append({name: values[:: args.decimate] for name, values in columns.items()})
                written += result.time_s[:: args.decimate].size
    if args.out is not None:
        print(f"wrote {written} rows of {args.passes} passes to {args.out}")
    if args.rrd is not None:
        print(f"wrote recording {args.rrd} (open with: {_viewer_command()} {args.rrd})")


def _describe(args: argparse.Namespace) -> None:
    corner = vehicle(args.vehicle, args.ground_pressure_kpa)
    snow = SnowCover(args.snow_depth_m, args.snow_density_gcc, args.final_density)
    rows = describe_corner(corner, snow)
    width = max(len(name) for name, _ in rows)
    if not snow.is_bare:  # the corner alone: no wheel behind another
        for warning in cover_warnings(corner, (snow.depth_m,) * 2, (snow.density_gcc,) * 2, trailing_wheels=False):
            _warn(warning)
    print(f"{args.vehicle}:")
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")


def _sweep(args: argparse.Namespace) -> None:
    from snowcontact.sweep import run_sweep

    if args.out is None:
        raise ParameterError("out", None, "an output table path (.csv or .parquet)")
    out = check_output("out", args.out, TABLE_OUTPUTS, _inputs(args))
    specs = _grid(args)

    def notice(line: str) -> None:
        print(f"snowcontact: {line}", file=sys.stderr)

    with _progress_bar(args.quiet, "scenarios", "scenario") as progress:
        rows = run_sweep(specs, out, workers=args.workers, scheduler=args.scheduler, progress=progress, notice=notice)
    print(f"wrote {len(rows)} scenario{'' if len(rows) == 1 else 's'} to {out}")


def _speed_limit(args: argparse.Namespace) -> None:
    from snowcontact.planner import check_search, speed_limits

    if args.out is not None:
        check_output("out", args.out, TABLE_OUTPUTS, _inputs(args))
    search = (args.accel_limit_g, args.min_speed_kmh, args.max_speed_kmh)
    check_search(*search, absorbed_power_limit_w=args.absorbed_power_limit_w)
    args.speed_kmh = str(args.min_speed_kmh)
    try:
        specs = _grid(args)  # each case checked at the slowest speed searched
    except ParameterError as error:
        if error.name == "speed_kmh":
            raise ParameterError("min_speed_kmh", args.min_speed_kmh, error.valid) from None
        if error.name == "dt_s":  # the steps of the slowest run do not fit the memory budget
            raise ParameterError(
                "min_speed_kmh", args.min_speed_kmh, f"a speed whose run fits in memory at --dt-s {args.dt_s:g}"
            ) from None
        raise
    with _progress_bar(args.quiet, "cases", "case") as progress:
        limits = speed_limits(
            specs,
            args.accel_limit_g,
            args.require_contact,
            args.min_speed_kmh,
            args.max_speed_kmh,
            absorbed_power_limit_w=args.absorbed_power_limit_w,
            progress=progress,
        )
    rows = [limit.row(spec) for spec, limit in zip(specs, limits, strict=True)]
    contact = " with the wheels on the ground" if args.require_contact else ""
    print(f"speed limits for a seat shock under {args.accel_limit_g:g} g{contact}, body off the snow:")
    for spec, limit in zip(specs, limits, strict=True):
        speed = f"{limit.speed_limit_kmh:6.2f} km/h" if limit.acceptable else "  none"
        print(
            f"  {spec.ground_label:>10} {spec.vehicle:>6} {spec.model:>14} snow {spec.snow_depth_m:.3f} m "
            f"{spec.snow_density_gcc:.3f} g/cm^3: {speed} (limited by {limit.limited_by}; "
            f"NRMM shock {limit.metrics.peak_shock_g:.2f} g)"
        )
        for warning in limit.warnings:  # of the run at the limit, as the table's warnings column has them
            _warn(f"{spec.vehicle} {spec.model} snow {spec.snow_depth_m:g} m at the limit: {warning}")
    if args.out is not None:
        write_rows(args.out, rows)
        print(f"wrote {args.out}")


def _numbers(name: str, text: str) -> list[float]:
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise ParameterError(name, text, "a list of numbers a,b,c") from None
    return values


def _mobility(args: argparse.Namespace) -> None:
    from snowcontact.mobility import MobilitySearch, mobility_limits, plot_mobility
    from snowcontact.validity import TESTED_SNOW_DENSITY_GCC, TESTED_SNOW_DEPTH_M, footprint_pressure_warning
    from snowcontact.vehicles import VEHICLES

    vehicles = [check_choice("vehicles", name.strip(), VEHICLES) for name in args.vehicles.split(",")]
    densities = _numbers("densities_gcc", args.densities_gcc)
    for density in densities:
        if not 0.0 < density < 0.5:
            raise ParameterError("densities_gcc", density, "a density in (0, 0.5) g/cm^3, below the compacted 0.5")
    check_workers(args.workers)  # before the search's warnings
    search = MobilitySearch(
        args.speed_kmh,
        args.max_depth_m,
        args.scan_step_m,
        args.resolution_m,
        args.model,
        args.tire_model,
        args.final_density,
    )
    if args.out is not None:
        check_output("out", args.out, TABLE_OUTPUTS)
    if args.plot is not None:
        check_output("plot", args.plot, (".png",))
    for name in dict.fromkeys(vehicles):
        footprint = footprint_pressure_warning(vehicle(name), search.setup)
        if footprint is not None:
            _warn(f"{name}: {footprint}")
    with _progress_bar(args.quiet, "cases", "case") as progress:
        limits = mobility_limits(vehicles, densities, search, args.workers, progress)
    print(
        f"deepest level snow crossed at {args.speed_kmh:g} km/h ({args.model}, {args.tire_model} tyre, torque drive, "
        f"{args.final_density} final density):"
    )
    for limit in limits:
        deepest_tried_m = max(run.depth_m for run in limit.runs)
        beyond = (
            f"stuck at {limit.stuck_depth_m:.2f} m by {limit.stopped_by}"
            if limit.stuck_depth_m is not None
            else f"crossed every depth tried, to {deepest_tried_m:g} m"
        )
        coefficients = ", ".join(
            f"{run.depth_m:g} m: {run.resistance_coefficient:.3f}"
            for run in sorted(limit.runs, key=lambda run: run.depth_m)
            if run.crossed
        )
        print(
            f"  {limit.vehicle:>6} {limit.density_gcc:.2f} g/cm^3: {limit.deepest_crossed_m:.2f} m, {beyond}; "
            f"resistance/weight {coefficients or 'none crossed'}"
        )
    low_m, high_m = TESTED_SNOW_DEPTH_M
    depths_m = [run.depth_m for limit in limits for run in limit.runs]
    low_gcc, high_gcc = TESTED_SNOW_DENSITY_GCC
    outside = [  # only what leaves the fit, each end on its own
        f"depths below {low_m:g} m (to {min(depths_m):g} m)" if min(depths_m) < low_m else "",
        f"depths above {high_m:g} m (to {max(depths_m):g} m)" if max(depths_m) > high_m else "",
        f"densities below {low_gcc:g} g/cm^3 (to {min(densities):g} g/cm^3)" if min(densities) < low_gcc else "",
        f"densities above {high_gcc:g} g/cm^3 (to {max(densities):g} g/cm^3)" if max(densities) > high_gcc else "",
    ]
    if any(outside):
        _warn(
            f"the search tried {' and '.join(part for part in outside if part)}, outside the {low_m * 100:g}-"
            f"{high_m * 100:g} cm and {low_gcc:g}-{high_gcc:g} g/cm^3 the CRREL snow laws were fitted to; the "
            "bulldozing is not calibrated on snow"
        )
    if args.out is not None:
        write_rows(args.out, [row for limit in limits for row in limit.rows()])
        print(f"wrote {args.out}")
    if args.plot is not None:
        plot_mobility(limits, args.plot)
        print(f"wrote {args.plot}")


def _reproduce(args: argparse.Namespace) -> None:
    from snowcontact import studies

    out = check_output_folder("out", args.out)
    with _progress_bar(args.quiet, "studies", "study") as progress:
        rows = studies.reproduce(out, args.quick, progress=progress)
    print(f"{len(rows)} results from {len({r.measure.study for r in rows})} studies: {out / 'summary.md'}")


def _bench(args: argparse.Namespace) -> None:
    import json

    from snowcontact import studies
    from snowcontact.output import atomic_path

    if args.json is not None:
        check_output("json", args.json, (".json",))
    benchmarks = studies.load_experiment(studies.EXPERIMENTS_DIR / "benchmarks.py")
    only = None if args.only is None else [name.strip() for name in args.only.split(",")]
    for name in only or ():
        if name not in benchmarks.BENCHMARKS:
            raise ParameterError("only", name, f"one of {', '.join(benchmarks.BENCHMARKS)}")
    results = benchmarks.run_all(args.quick, args.sweep_10000, only)
    if args.json is not None:
        with atomic_path(Path(args.json)) as temporary:
            temporary.write_text(json.dumps(results, indent=2))
        print(f"wrote {args.json}")


def _generate_models(args: argparse.Namespace) -> None:
    from snowcontact.multibody.publish import MODELS_DIR, in_source_tree, write_models

    if args.out is None and not in_source_tree():
        raise ParameterError("out", None, "a folder to write the models to (this installation has no source tree)")
    if args.out is not None and not args.out.strip():
        raise ParameterError("out", args.out, "a non-empty folder path")
    root = Path(args.out) if args.out is not None else MODELS_DIR
    if root.exists() and not root.is_dir():
        raise ParameterError("out", str(root), "a folder (existing or new)")
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ParameterError("out", str(root), f"a folder that can be created ({error.strerror})") from None
    check_output("out", root / "README.md")
    for path in write_models(root):
        print(path)


COMMANDS = {
    "run": _run,
    "describe": _describe,
    "sweep": _sweep,
    "speed-limit": _speed_limit,
    "mobility": _mobility,
    "reproduce": _reproduce,
    "bench": _bench,
    "generate-models": _generate_models,
}


def main(argv: list[str] | None = None) -> int:
    parser, table = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)

    def command() -> None:
        args = parser.parse_args(argv)
        if getattr(args, "config", None) is not None:
            table[args.command].apply_config(args.config)
            args = parser.parse_args(argv)
        COMMANDS[args.command](args)

    return reporting(command, {name for command in table.values() for name in command.types})


def reporting(work: typing.Callable[[], None], options: typing.Collection[str] = ()) -> int:
    """Run ``work`` as every command runs, and its exit status: bad input is one line naming the option (among
    ``options``, spelled as a flag) and 2, a machine's error or a failed simulation one line and 1, an interrupt
    (Ctrl-C, SIGTERM) 130, with every output whole or absent."""
    try:
        with interruptible():
            work()
    except ParameterError as error:
        name = _flag(error.name) if error.name in options else error.name
        print(f"snowcontact: error: {error.message(name)}", file=sys.stderr)
        return 2
    except (SimulationDiverged, SweepWorkerFailed) as error:
        print(f"snowcontact: error: {error}", file=sys.stderr)
        return 1
    except SweepInterrupted as stop:
        print(f"snowcontact: {stop}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("snowcontact: stopped", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of its output left (`snowcontact ... | head`): nothing to say to it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # Python's recipe: no error at exit's flush
        return 1
    except OSError as error:  # a machine's error, not the input's (a full disk): the outputs are whole or absent
        where = f": {error.filename}" if error.filename else ""
        print(f"snowcontact: error: {error.strerror or error}{where}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
