"""The table of vehicle models: everything the rest of the code asks of a model, in one entry per model.

``MODELS[name]`` says a model's wheel tracks, the corner of each wheel, its default setup per ground
contact, what it refuses, the body outputs it logs and how it runs its blocks of rows. Nothing else
switches on a model's name: a new vehicle is an entry here and its MJCF builder (DEVELOPERS.md,
"Vehicle models", says what else a new body shape needs). This module imports neither MuJoCo nor
trimesh: the MuJoCo entries reach their builders and step loops only when a run asks for them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

from snowcontact.errors import ParameterError, check_choice
from snowcontact.scenario import TRACK_Y_M, Scenario
from snowcontact.snow import RutMemory
from snowcontact.terrain import CircularBump, FlatGround
from snowcontact.tire import VehicleSetup
from snowcontact.vehicles import FullCar, HalfCar, VehicleCorner

if TYPE_CHECKING:
    from snowcontact.result import Result
    from snowcontact.runs import ResolvedRun

GroundContact = Literal["wong", "native"]
GROUND_CONTACTS: tuple[str, ...] = get_args(GroundContact)
"""``wong``: the snow law's contact (a passive force on each wheel); ``native``: MuJoCo's own contact of the round
tyre collider on the ground and bump meshes (bare ground, the report's setup)."""
Backend = Literal["compiled", "python"]
BACKENDS: tuple[str, ...] = get_args(Backend)
"""How a MuJoCo model's contact and step loop run: ``compiled`` (native code, the default) or ``python`` (the
reference)."""


@dataclass(frozen=True)
class BodyOutput:
    """A body column of a MuJoCo model's results: a joint's position (``joint``) or the vertical reading of an
    acceleration sensor less gravity (``accel_sensor``), as the generated MJCF names them."""

    column: str
    joint: str | None = None
    accel_sensor: str | None = None


@dataclass(frozen=True)
class Model:
    """One vehicle model of ``MODELS``.

    Attributes:
        name: its name on the command line and in results (``Result.model``).
        description: one line for help texts.
        tracks: its wheel tracks as ``Scenario.on_side`` takes them: ``("both",)``, one along the centre line,
            or ``("left", "right")``.
        corners: each wheel's corner from the preset's front corner, in the model's wheel (MJCF body) order.
        vehicle_xml: MuJoCo models: ``vehicle_xml(corner, native_solref, driven, cab_mounts)``, the vehicle's
            MJCF; None for the analytic model.
        body_outputs: what a MuJoCo model logs of its body beyond ``body_z_m`` and ``speed_mps``.
        obstacle_sides: the ``Scenario.obstacle_side`` values it can run (a one-sided bump needs two tracks).
        cab: it has a cab on body mounts (``VehicleSetup.cab_mounts`` can make it rigid).
    """

    name: str
    description: str
    tracks: tuple[str, ...]
    corners: Callable[[VehicleCorner], tuple[VehicleCorner, ...]]
    vehicle_xml: Callable[[VehicleCorner, str, bool, bool], str] | None = None
    body_outputs: tuple[BodyOutput, ...] = ()
    obstacle_sides: tuple[str, ...] = ("both",)
    cab: bool = False

    @property
    def multibody(self) -> bool:
        """A MuJoCo model: ground contacts, setups and backends to choose, a snow field it presses step by step."""
        return self.vehicle_xml is not None

    @property
    def batches_elastic_runs(self) -> bool:
        """Runs of it on elastic snow can be integrated together, as one batch (``simulate_quarter_car_batch``)."""
        return not self.multibody

    @property
    def ground_contacts(self) -> tuple[str, ...]:
        return GROUND_CONTACTS if self.multibody else ("wong",)

    @property
    def lane_half_width_m(self) -> float:
        """How far its outermost wheel track lies from its centre line, m (a lane's snow field covers it)."""
        return TRACK_Y_M if len(self.tracks) > 1 else 0.0

    def default_setup(self, ground_contact: str = "wong") -> VehicleSetup:
        """Radial tyre, normal force, torque drive on the snow law's contact of a MuJoCo model; the report's setup
        for the analytic quarter-car and for native contact (MuJoCo's round collider at constant speed)."""
        if not self.multibody or ground_contact == "native":
            return VehicleSetup.as_in_report()
        return VehicleSetup()

    def holds_run_whole(self, ground_contact: str) -> bool:
        """Whether a run of it is held whole, whatever its consumer keeps (its memory is budgeted so): the analytic
        quarter-car integrates the whole run at once, native contact samples its whole track."""
        return not self.multibody or ground_contact == "native"

    def check(self, scenario: Scenario, ground_contact: str, setup: VehicleSetup) -> None:
        """Refuse what this model cannot run: a ground contact, a setup or a scenario it does not have."""
        check_choice("ground_contact", ground_contact, GROUND_CONTACTS)
        if ground_contact not in self.ground_contacts:
            raise ParameterError(
                "ground_contact", ground_contact, " or ".join(self.ground_contacts) + f" for model {self.name}"
            )
        if not self.multibody and not setup.is_report:
            for name, value, report in zip(
                ("tire_model", "contact_force", "drive"),
                (setup.tire_model, setup.contact_force, setup.drive),
                ("point", "vertical", "constant-speed"),
                strict=True,
            ):
                if value != report:
                    raise ParameterError(name, value, f"{report} for model {self.name} (the report's analytic model)")
        if scenario.obstacle_side not in self.obstacle_sides:
            models = ", ".join(name for name, model in MODELS.items() if scenario.obstacle_side in model.obstacle_sides)
            raise ParameterError("obstacle_side", scenario.obstacle_side, f"both for models other than {models}")
        if self.multibody:
            check_contact(scenario, ground_contact, setup)

    def blocks(self, run: ResolvedRun, progress=None) -> Iterator[Result]:
        """The run as consecutive blocks of rows, each a ``Result``: the analytic model's as one block, a MuJoCo
        model's in memory that does not grow with the run."""
        if not self.multibody:
            from snowcontact.quarter_car import simulate_quarter_car

            yield simulate_quarter_car(run.scenario, run.rut, progress)
            return
        from snowcontact.multibody.stepping import mujoco_blocks

        yield from mujoco_blocks(run, progress)
        # The snow it pressed holds its wheels' ruts: a later run there meets them ahead (trailing_resistance_n).
        memories = [run.field] if run.field is not None else [run.rut] if isinstance(run.rut, RutMemory) else run.rut
        if run.scenario.snow.memory != "plastic":  # elastic snow pressed nothing
            memories = None
        for memory in {id(memory): memory for memory in memories or ()}.values():
            memory.wheels_through += len(self.corners(run.scenario.corner)) // len(self.tracks)


def check_contact(scenario: Scenario, ground_contact: str, setup: VehicleSetup) -> None:
    """Refuse what a MuJoCo model's contact cannot do: native MuJoCo contact on snow, a pulling tyre, a
    wheel-following profile, other grounds or a driven or radial tyre; a radial tyre that pulls."""
    native = ground_contact == "native"
    if native and not scenario.snow.is_bare:
        raise ParameterError("ground_contact", ground_contact, "wong when snow_depth_m > 0 (native is bare ground)")
    if native and not scenario.unilateral:
        raise ParameterError("tire_contact", scenario.tire_contact, "unilateral with native contact")
    if native and scenario.profile != "point":
        raise ParameterError("profile", scenario.profile, "point with native contact (the mesh shapes the contact)")
    if native and not isinstance(scenario.ground, CircularBump | FlatGround):
        raise ParameterError("ground_contact", ground_contact, "wong for grounds other than flat or a bump")
    if setup.tire_model == "radial" and not scenario.unilateral:
        raise ParameterError("tire_contact", scenario.tire_contact, "unilateral with the radial tyre (its rays push)")
    if native and (setup.tire_model, setup.drive) != ("point", "constant-speed"):
        raise ParameterError(
            "ground_contact", ground_contact, "wong with a radial tyre or torque drive (native is the round collider)"
        )


def _quarter_car_xml(corner: VehicleCorner, solref: str, driven: bool, cab_mounts: bool) -> str:
    from snowcontact.multibody import mjcf

    return mjcf.quarter_car_xml(corner, solref, driven=driven)


def _half_car_xml(corner: VehicleCorner, solref: str, driven: bool, cab_mounts: bool) -> str:
    from snowcontact.multibody import mjcf

    return mjcf.half_car_xml(HalfCar.from_front_corner(corner), solref, driven=driven)


def _full_car_xml(corner: VehicleCorner, solref: str, driven: bool, cab_mounts: bool) -> str:
    from snowcontact.multibody import mjcf

    full = FullCar.from_half_car(HalfCar.from_front_corner(corner))
    return mjcf.full_car_xml(full, solref, driven=driven, cab_mounts=cab_mounts)


def _half_car_corners(corner: VehicleCorner) -> tuple[VehicleCorner, ...]:
    half = HalfCar.from_front_corner(corner)
    return half.front, half.rear


def _full_car_corners(corner: VehicleCorner) -> tuple[VehicleCorner, ...]:
    return FullCar.from_half_car(HalfCar.from_front_corner(corner)).corners


_CG_AND_SEAT = (
    BodyOutput("body_accel_cg_mps2", accel_sensor="chassis_acc"),
    BodyOutput("body_accel_seat_mps2", accel_sensor="seat_acc"),
)
MODELS: dict[str, Model] = {
    "quarter": Model(
        "quarter", "the report's analytic quarter-car (two masses, RK4)", ("both",), lambda corner: (corner,)
    ),
    "quarter-mujoco": Model(
        "quarter-mujoco",
        "MuJoCo quarter-car (models/hmmwv_quarter)",
        ("both",),
        lambda corner: (corner,),
        _quarter_car_xml,
        (BodyOutput("body_accel_mps2", accel_sensor="chassis_acc"),),
    ),
    "half-mujoco": Model(
        "half-mujoco",
        "MuJoCo half-car, heave and pitch (models/hmmwv_half)",
        ("both",),
        _half_car_corners,
        _half_car_xml,
        (BodyOutput("pitch_rad", joint="pitch"), *_CG_AND_SEAT),
    ),
    "full-mujoco": Model(
        "full-mujoco",
        "MuJoCo full car, two wheel tracks, the cab on its mounts (models/hmmwv_full)",
        ("left", "right"),
        _full_car_corners,
        _full_car_xml,
        (
            BodyOutput("pitch_rad", joint="pitch"),
            BodyOutput("roll_rad", joint="roll"),
            BodyOutput("cab_accel_mps2", accel_sensor="cab_acc"),
            *_CG_AND_SEAT,
        ),
        obstacle_sides=("both", "left", "right"),
        cab=True,
    ),
}
"""The vehicle models by name; the first is the default."""
ModelName = Literal["quarter", "quarter-mujoco", "half-mujoco", "full-mujoco"]


def model_named(name: str) -> Model:
    """The ``MODELS`` entry of ``name``, or a ``ParameterError`` naming the valid ones."""
    check_choice("model", name, tuple(MODELS))
    return MODELS[name]
