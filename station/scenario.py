"""The typed scenario of the bin-picking station, loaded strictly from YAML.

A :class:`Scenario` is a tree of frozen dataclasses. Its values come from
``station/scenarios/default.yaml`` (the one place where defaults live, every
value documented there), optionally replaced by a user's YAML file (a partial
tree, merged key by key) and by inline overrides ``"a.b=value"`` (the value is
read as YAML, so ``plant.time_step=0.003`` is a float and ``planner=random`` a
string).

Loading is strict: an unknown key, a missing key, a value of the wrong type or
outside its plausible range (:data:`RANGES`) is a :class:`ScenarioError` that
names the dotted key (the machinery: :mod:`ncgrasp.station.scenario_loading`). The loader never edits its caller's objects; every
dataclass is frozen.

Examples
--------
>>> s = load_scenario(None, ["object_name=box", "planner=random"])
>>> s.object_name, s.planner
('box', 'random')
"""
from __future__ import annotations

import dataclasses
import functools
import math
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional, Sequence

from ncgrasp.models.real_hand import pad_dynamic_friction
import ncgrasp.models.objects
from ncgrasp.station.checks import check_nonneg, check_positive
from ncgrasp.station.perception.config import Perception  # the scenario's perception section (typed there)
from ncgrasp.station.scenario_loading import (RANGES, ScenarioError, apply_override, check_ranges, convert,
                                              merge_tree, ranges_markdown, read_yaml, to_plain)

#: the file holding every default value
DEFAULT_SCENARIO_PATH = Path(__file__).with_name("scenarios") / "default.yaml"

KNOWN_PLANNERS = ("nc", "random", "random_topk")   # random_topk: the equal-budget random baseline


#: (``RANGES``, ``ScenarioError`` and ``ranges_markdown`` live in scenario_loading)
__all__ = ["DEFAULT_SCENARIO_PATH", "KNOWN_PLANNERS", "RANGES", "ScenarioError", "ranges_markdown",
           "Range", "PlantSettings", "ObjectRandomization", "GuardedClosing", "HandSettings", "ArmSettings",
           "TrajectoryLimits", "IkSettings", "GraspSelection", "Thresholds", "Workcell", "Scenario",
           "load_scenario", "scenario_with"]


# --------------------------------------------------------------------------- #
# the dataclass tree
# --------------------------------------------------------------------------- #
@dataclass(frozen=True)
class Range:
    """A closed interval ``[low, high]`` sampled uniformly (``low == high``: fixed)."""

    low: float
    high: float
    #: its checks' messages do not name its dotted key (the loader prefixes it)
    KEYLESS_ERRORS: typing.ClassVar[bool] = True

    def __post_init__(self):
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ScenarioError(f"range bounds must be finite, got [{self.low}, {self.high}]")
        if self.low > self.high:
            raise ScenarioError(f"range low {self.low} > high {self.high}")

    def sample(self, rng) -> float:
        """One uniform draw from ``rng`` (a ``numpy.random.Generator``)."""
        if self.low == self.high:
            return float(self.low)
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class PlantSettings:
    """Discrete MultibodyPlant settings (see ``MultibodyPlantConfig``)."""

    time_step: float
    contact_model: Literal["point", "hydroelastic_with_fallback", "hydroelastic"]
    discrete_contact_approximation: Literal["sap", "lagged", "similar"]
    penetration_allowance: float
    stiction_tolerance: float
    hydroelastic_modulus: float
    hydroelastic_resolution: float
    hunt_crossley_dissipation: float
    #: ``filtered``: the simulation skips hand body pairs of one chain that cannot touch
    #: (:mod:`ncgrasp.station.self_contact`); ``all``: it checks them every step
    hand_chain_contact: Literal["filtered", "all"]

    def __post_init__(self):
        _positive("plant.time_step", self.time_step)
        _positive("plant.hydroelastic_modulus", self.hydroelastic_modulus)
        _positive("plant.hydroelastic_resolution", self.hydroelastic_resolution)
        _nonneg("plant.hunt_crossley_dissipation", self.hunt_crossley_dissipation)
        _positive("plant.penetration_allowance", self.penetration_allowance)
        _positive("plant.stiction_tolerance", self.stiction_tolerance)


@dataclass(frozen=True)
class ObjectRandomization:
    """How the object is dropped into the bin and its randomized physics."""

    drop_xy_halfwidth: float
    drop_height: float
    drop_orientation: Literal["uniform", "upright"]
    friction: Range
    mass_scale: Range
    settle_time: float
    settle_max_time: float
    settle_speed: float
    settle_damping: float

    def __post_init__(self):
        _nonneg("object.drop_xy_halfwidth", self.drop_xy_halfwidth)
        _positive("object.drop_height", self.drop_height)
        _positive("object.settle_time", self.settle_time)
        if self.settle_max_time < self.settle_time:
            raise ScenarioError("object.settle_max_time must be >= object.settle_time")
        _positive("object.settle_speed", self.settle_speed)
        _nonneg("object.settle_damping", self.settle_damping)
        if self.friction.low <= 0:
            raise ScenarioError("object.friction.low must be > 0")
        if self.mass_scale.low <= 0:
            raise ScenarioError("object.mass_scale.low must be > 0")


@dataclass(frozen=True)
class GuardedClosing:
    """The sensor-guarded closing (:mod:`ncgrasp.station.closing`), used when ``hand.closing: guarded``.

    Every joint's reference moves from the pre-shape towards the grasp's planned
    angles (all joints arrive together) at ``close_speed``, then at ``creep_speed``
    within ``creep_band`` of them and beyond (up to ``hand.close_overshoot``).
    A joint latches (holds its angle) when its flange or a more distal one of
    the same finger reports ``contact_threshold``; once every finger touches,
    the balanced squeeze torques (a grasp-force optimisation on the planned
    contacts, joint torques bounded by ``squeeze_torque``, friction
    ``squeeze_friction``) ramp in over ``squeeze_ramp`` while the latched joints'
    position stiffness goes from ``track_kp`` to ``squeeze_hold_kp`` (0: the squeeze
    torque alone presses, no spring pulls the finger back to where it touched); closing ends when the
    tactile forces stay within ``steady_tolerance`` for ``steady_time``, or at
    ``timeout``.
    """

    close_speed: float
    creep_speed: float
    creep_band: float
    contact_threshold: float
    track_kp: float
    track_kd: float
    squeeze_torque: float
    squeeze_friction: float
    squeeze_ramp: float
    squeeze_hold_kp: float
    steady_tolerance: float
    steady_time: float
    timeout: float

    def __post_init__(self):
        for name in ("close_speed", "creep_speed", "contact_threshold", "track_kp", "squeeze_friction",
                     "steady_tolerance", "steady_time", "timeout"):
            _positive(f"hand.guarded.{name}", getattr(self, name))
        for name in ("creep_band", "track_kd", "squeeze_torque", "squeeze_ramp", "squeeze_hold_kp"):
            _nonneg(f"hand.guarded.{name}", getattr(self, name))
        if self.creep_speed > self.close_speed:
            raise ScenarioError("hand.guarded.creep_speed must be <= hand.guarded.close_speed")


@dataclass(frozen=True)
class HandSettings:
    """The Dora Hand's drive: PD on finger joints, output clipped at the torque limit.

    ``closing`` picks how the hand closes on a grasp: ``pd`` (a soft PD towards
    the planned angles + ``close_overshoot`` for ``close_time``) or ``guarded``
    (the sensor-guarded closing of ``guarded``). ``spin_angle`` (rad) is the held
    angle of the two spin joints (0: left and right bend toward middle); the grasp
    databases are planned with it. ``systems`` picks the hand's
    Python systems: ``fast`` (the vectorised tactile sensor, the driver sampled at
    its servo rate with held torques) or ``reference`` (the per-face tactile loop
    and the driver whose torques follow the plant's state on every query, its logic
    at the plant's step: the pre-issue-25 station, kept to benchmark side by side).
    """

    finger_torque_limit: Range
    kp: float
    kd: float
    preshape_open: float
    close_overshoot: float
    close_time: float
    open_time: float
    closing: Literal["pd", "guarded"]
    guarded: GuardedClosing
    spin_angle: float
    systems: Literal["fast", "reference"] = "fast"

    def __post_init__(self):
        if not abs(self.spin_angle) <= math.pi / 2:
            raise ScenarioError(f"hand.spin_angle must be within +-pi/2 rad, got {self.spin_angle}")
        if self.finger_torque_limit.low < 0:
            raise ScenarioError("hand.finger_torque_limit.low must be >= 0")
        _positive("hand.kp", self.kp)
        _nonneg("hand.kd", self.kd)
        _nonneg("hand.preshape_open", self.preshape_open)
        _nonneg("hand.close_overshoot", self.close_overshoot)
        _positive("hand.close_time", self.close_time)
        _positive("hand.open_time", self.open_time)


@dataclass(frozen=True)
class ArmSettings:
    """Plant-level PD gains of the arm and lifter (gravity compensated)."""

    kp: float
    kd: float
    lifter_kp: float
    lifter_kd: float
    base_kp: float
    base_kd: float
    base_yaw_kp: float
    base_yaw_kd: float

    def __post_init__(self):
        for name in ("kp", "kd", "lifter_kp", "lifter_kd", "base_kp", "base_kd", "base_yaw_kp", "base_yaw_kd"):
            _positive(f"arm.{name}", getattr(self, name))


@dataclass(frozen=True)
class TrajectoryLimits:
    """Ruckig limits and the geometry of approach, lift and transport."""

    velocity_scale: float
    max_acceleration: float
    max_jerk: float
    approach_distance: float
    lift_height: float
    drop_height: float
    cartesian_steps: int
    sample_dt: float
    hold_time: float
    base_yaw_velocity: float
    base_yaw_acceleration: float
    base_yaw_jerk: float

    def __post_init__(self):
        _positive("trajectory.base_yaw_velocity", self.base_yaw_velocity)
        _positive("trajectory.base_yaw_acceleration", self.base_yaw_acceleration)
        _positive("trajectory.base_yaw_jerk", self.base_yaw_jerk)
        if not 0 < self.velocity_scale <= 1:
            raise ScenarioError("trajectory.velocity_scale must be in (0, 1]")
        _positive("trajectory.max_acceleration", self.max_acceleration)
        _positive("trajectory.max_jerk", self.max_jerk)
        _positive("trajectory.approach_distance", self.approach_distance)
        _positive("trajectory.lift_height", self.lift_height)
        _positive("trajectory.drop_height", self.drop_height)
        if self.cartesian_steps < 2:
            raise ScenarioError("trajectory.cartesian_steps must be >= 2")
        _positive("trajectory.sample_dt", self.sample_dt)
        _nonneg("trajectory.hold_time", self.hold_time)


@dataclass(frozen=True)
class IkSettings:
    """Collision-aware inverse kinematics of lifter + arm (base fixed)."""

    num_seeds: int
    position_tolerance: float
    orientation_tolerance_deg: float
    min_distance: float
    influence_distance: float
    hand_probe: bool

    def __post_init__(self):
        if self.num_seeds < 1:
            raise ScenarioError("ik.num_seeds must be >= 1")
        _positive("ik.position_tolerance", self.position_tolerance)
        _positive("ik.orientation_tolerance_deg", self.orientation_tolerance_deg)
        _nonneg("ik.min_distance", self.min_distance)
        if self.influence_distance <= self.min_distance:
            raise ScenarioError("ik.influence_distance must exceed ik.min_distance")


@dataclass(frozen=True)
class GraspSelection:
    """Which grasps of the database are tried, in which order (same rule for both planners)."""

    ranking_metric: Literal["expanded_l1", "expanded_linf", "standard_l1", "standard_linf"]
    max_approach_z: float
    database_grasps: int
    #: "resting_planes": both planners fill the station's databases with grasps that clear the
    #: floor on at least one of the object's resting planes (ncgrasp.planning.grasp.support);
    #: "none": free-space databases, as the paper's simulation plans them
    database_support: Literal["resting_planes", "none"]
    #: executable grasps without force closure (ranking score <= 0): "last", ranked after every
    #: grasp in force closure by the same wrench space's volume; "drop", never tried
    non_force_closure: Literal["last", "drop"]

    def __post_init__(self):
        if self.database_grasps < 1:
            raise ScenarioError("selection.database_grasps must be >= 1")
        if not -1.0 <= self.max_approach_z <= 1.0:
            raise ScenarioError("selection.max_approach_z must be in [-1, 1]")


@dataclass(frozen=True)
class RetrievalSettings:
    """Bin-aware retrieval (ncgrasp.station.retrieval.search): the executability check of every
    database grasp, then the ranking among the executable ones, then IK and trajectories in
    that order within a budget.

    ``max_overlap``, ``point_spacing`` and ``sweep_resolution`` (m) configure the check
    (:class:`ncgrasp.station.retrieval.executable.ExecutableConfig`, whose docstring argues the
    3 mm tolerance); ``max_overlap`` is also the planner's finger-bin floor tolerance.
    ``time_budget_s`` is a CPU-time budget in seconds, charged deterministically: every IK solve
    of the pick planner costs ``ik_solve_cost_s`` (the measured median CPU of one solve), so
    the same seed tries the same candidates on any machine load (bit-reproducible trials).
    """

    max_overlap: float
    point_spacing: float
    sweep_resolution: float
    time_budget_s: float
    ik_solve_cost_s: float

    def __post_init__(self):
        for name in ("max_overlap", "point_spacing", "sweep_resolution", "time_budget_s", "ik_solve_cost_s"):
            _positive(f"retrieval.{name}", getattr(self, name))
        if self.point_spacing >= self.max_overlap:
            raise ScenarioError("retrieval.point_spacing must be below retrieval.max_overlap (the sampled "
                                "check certifies max_overlap minus the points' covering radius)")


@dataclass(frozen=True)
class Thresholds:
    """Outcome classification thresholds (see ncgrasp.station.trial.classify)."""

    slip_distance: float
    slip_angle_deg: float
    loss_distance: float
    delivery_half_x: float
    delivery_half_y: float
    delivery_max_height: float
    max_speed: float

    def __post_init__(self):
        _positive("thresholds.slip_distance", self.slip_distance)
        _positive("thresholds.slip_angle_deg", self.slip_angle_deg)
        if self.loss_distance <= self.slip_distance:
            raise ScenarioError("thresholds.loss_distance must exceed thresholds.slip_distance")
        _positive("thresholds.delivery_half_x", self.delivery_half_x)
        _positive("thresholds.delivery_half_y", self.delivery_half_y)
        _positive("thresholds.delivery_max_height", self.delivery_max_height)
        _positive("thresholds.max_speed", self.max_speed)


@dataclass(frozen=True)
class Workcell:
    """Where the robot's base stands while picking (world frame)."""

    base_x: float
    base_y: float
    base_yaw_deg: float
    lifter_height: float
    park_arm: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a trial except its seed-derived draws.

    ``seed`` is the default trial seed (``run_trial(scenario, seed)`` takes it
    explicitly); ``grasp_db`` is a database file, or ``None`` for the user
    cache built by ``ncgrasp.planning.grasp.database_cache.get_or_build``.
    """

    object_name: str
    planner: str
    seed: int
    grasp_db: Optional[str]
    plant: PlantSettings
    workcell: Workcell
    object: ObjectRandomization
    perception: Perception
    hand: HandSettings
    arm: ArmSettings
    trajectory: TrajectoryLimits
    ik: IkSettings
    selection: GraspSelection
    retrieval: RetrievalSettings
    thresholds: Thresholds

    def __post_init__(self):
        known = ncgrasp.models.objects.names()
        if self.object_name not in known:
            raise ScenarioError(f"object_name: unknown object {self.object_name!r}; "
                                f"choose one of {', '.join(known)}")
        if self.planner not in KNOWN_PLANNERS:
            raise ScenarioError(f"planner: unknown planner {self.planner!r}; "
                                f"choose one of {', '.join(KNOWN_PLANNERS)}")
        if not 0 <= self.seed < 2 ** 32:
            raise ScenarioError(f"seed must be an integer in [0, 2^32), got {self.seed}")
        check_ranges(self.to_dict())
        _check_friction_reachable(self.object.friction)

    def to_dict(self) -> dict:
        """A JSON-serializable nested dict (tuples become lists)."""
        return to_plain(dataclasses.asdict(self))


# --------------------------------------------------------------------------- #
# loading
# --------------------------------------------------------------------------- #
def load_scenario(path: str | Path | None = None, overrides: Sequence[str] = ()) -> Scenario:
    """Load the default scenario, merge ``path`` (partial YAML) and ``overrides``.

    Parameters
    ----------
    path : str or Path or None
        A YAML file holding any subset of the scenario tree; ``None`` = defaults only.
    overrides : sequence of str
        ``"a.b=value"`` strings applied last, in order; ``value`` is parsed as YAML.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Unknown or missing key, wrong type, invalid value, unreadable file.
    """
    tree = read_yaml(DEFAULT_SCENARIO_PATH)
    if path is not None:
        user = read_yaml(Path(path))
        tree = merge_tree(tree, user, prefix="")
    for item in overrides:
        tree = apply_override(tree, item)
    return convert(Scenario, tree, "")


def scenario_with(scenario: Scenario, overrides: Sequence[str]) -> Scenario:
    """A new scenario equal to ``scenario`` with ``"a.b=value"`` overrides applied."""
    tree = scenario.to_dict()
    for item in overrides:
        tree = apply_override(tree, item)
    return convert(Scenario, tree, "")


def _check_friction_reachable(friction: Range) -> None:
    """The drawn object-finger friction must be reachable with the hand's pads.

    Drake combines two coefficients as 2ab/(a + b) < 2b, so with pads of
    dynamic coefficient b the object-finger value must stay below 2b
    (ncgrasp.station.trial.physics.object_friction).
    """
    pad = _pad_friction()
    if friction.high >= 2.0 * pad:
        raise ScenarioError(f"object.friction.high = {friction.high:g} cannot be simulated: Drake combines the "
                            f"object's and the finger pads' coefficients as 2ab/(a+b), which stays below "
                            f"2 x {pad:g} = {2 * pad:g}")


@functools.lru_cache(maxsize=1)
def _pad_friction() -> float:
    """The shipped hand's pad friction (read once per process)."""
    return pad_dynamic_friction()


def _positive(name: str, value: float) -> None:
    check_positive(name, value, ScenarioError)


def _nonneg(name: str, value: float) -> None:
    check_nonneg(name, value, ScenarioError)