"""A sweep's grid: the varied scenario keys, their coupled keys and the points.

``--vary KEY=v1,v2,...`` (once or twice) names a numeric key of the station
scenario (``station/scenarios/default.yaml``) and its values.  Each point of
the grid (the product of the axes) is a set of ``--set``-style overrides:

* a *drawn* key, a :class:`~ncgrasp.station.scenario.Range` sampled per trial
  (``hand.finger_torque_limit``, ``object.friction``, ``object.mass_scale``),
  is pinned at the value: ``KEY.low = KEY.high = v``;
* a scalar key is set: ``KEY = v`` (an integer key takes integers only);
* a key with a coupled key (:data:`COUPLING_RULES`) moves it too.

Keys a campaign sets per trial (object, planner, seed, grasp database),
non-numeric keys, unknown keys, a key also fixed by ``--set`` and values the
scenario refuses are :class:`~ncgrasp.experiments.errors.UsageError` lines,
raised before anything is created.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ncgrasp.experiments.campaign.fingerprint import PER_TRIAL_KEYS
from ncgrasp.experiments.errors import UsageError
from ncgrasp.station.scenario import ScenarioError, load_scenario

#: at most this many --vary axes and values per axis
MAX_AXES = 2
MAX_VALUES = 50


@dataclass(frozen=True)
class CouplingRule:
    """One row of the coupling table.

    Attributes
    ----------
    key : the varied key.
    coupled : the key that moves with it.
    kind : ``"ratio"`` (``coupled = key × base coupled / base key``, written as an
        override) or ``"in code"`` (no override: the station derives it; ``rule`` says how).
    rule : the rule in words, as printed and reported.
    """

    key: str
    coupled: str
    kind: str
    rule: str


#: The coupling rules: a varied key moves its coupled key as stated here (and nothing else moves).
COUPLING_RULES: tuple[CouplingRule, ...] = (
    CouplingRule("hand.finger_torque_limit", "hand.guarded.squeeze_torque", "ratio",
                 "squeeze torque = torque limit × (base squeeze torque / base torque limit): the squeeze keeps "
                 "its share of the grip budget, and the hold its margin below the limit (default 0.25 / 0.3)"),
    CouplingRule("object.friction", "hand.guarded.squeeze_friction", "in code",
                 "no override: the squeeze counts on min(hand.guarded.squeeze_friction, object.friction.low) "
                 "(station/closing/command.py), i.e. min(base squeeze friction, v) at a pinned friction v"),
)


@dataclass(frozen=True)
class Axis:
    """One varied key: ``kind`` is ``"range"`` (pinned low = high = v) or ``"scalar"``."""

    key: str
    values: tuple[float, ...]
    kind: str
    integer: bool = False

    def text(self, v: float) -> str:
        """The value as written in directory names and overrides (``0.6``, ``1.0``, ``12``)."""
        return str(int(v)) if self.integer else repr(float(v))


@dataclass(frozen=True)
class Coupled:
    """A coupling as applied in this sweep: the rule and, for a ratio, the base values it comes from."""

    rule: CouplingRule
    base_key: float | None = None
    base_coupled: float | None = None

    @property
    def factor(self) -> float | None:
        return None if self.base_key is None else self.base_coupled / self.base_key

    def statement(self) -> str:
        r = self.rule
        if self.factor is None:
            return f"{r.coupled} follows {r.key} in the station's code (no override written)"
        return (f"{r.coupled} = {self.factor:.6g} × {r.key} (base scenario: {self.base_coupled:g} / "
                f"{self.base_key:g})")

    def value(self, v: float) -> float:
        return float(f"{self.factor * v:.10g}")


@dataclass(frozen=True)
class SweepPoint:
    """One campaign of the sweep: ``name`` is its directory, ``OUT/<key>=<value>[,<key2>=<value2>]``."""

    name: str
    values: tuple[float, ...]
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class SweepPlan:
    """The grid: axes, the couplings applied, and the points in run order (first axis outer)."""

    axes: tuple[Axis, ...]
    couplings: tuple[Coupled, ...]
    points: tuple[SweepPoint, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"axes": [{"key": a.key, "kind": a.kind, "integer": a.integer, "values": list(a.values)}
                         for a in self.axes],
                "couplings": [c.statement() for c in self.couplings],
                "points": [{"name": p.name, "values": list(p.values), "overrides": list(p.overrides)}
                           for p in self.points]}


def parse_vary(text: str) -> tuple[str, list[float]]:
    """``"KEY=v1,v2,..."`` -> ``(KEY, [v1, v2, ...])`` (finite numbers, distinct)."""
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise UsageError(f"--vary {text!r}: expected KEY=v1,v2,... (e.g. hand.finger_torque_limit=0.3,0.6)")
    items = [s.strip() for s in rest.split(",")]
    if not rest.strip() or any(not s for s in items):
        raise UsageError(f"--vary {key}: empty value in {rest!r}; give comma-separated numbers")
    values = []
    for s in items:
        try:
            v = float(s)
        except ValueError:
            raise UsageError(f"--vary {key}: {s!r} is not a number") from None
        if not math.isfinite(v):
            raise UsageError(f"--vary {key}: {s!r} is not a finite number")
        values.append(v)
    if len(set(values)) != len(values):
        raise UsageError(f"--vary {key}: a value repeats in {rest!r}")
    if len(values) > MAX_VALUES:
        raise UsageError(f"--vary {key}: at most {MAX_VALUES} values, got {len(values)}")
    return key, values


def _lookup(tree: Mapping[str, Any], key: str) -> Any:
    node: Any = tree
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise UsageError(f"--vary {key}: unknown scenario key (see station/scenarios/default.yaml)")
        node = node[part]
    return node


def _axis(key: str, values: list[float], tree: Mapping[str, Any]) -> Axis:
    if key.split(".")[0] in PER_TRIAL_KEYS:
        raise UsageError(f"--vary {key}: a campaign sets {key} per trial (use --objects, --planners, --seed)")
    node = _lookup(tree, key)
    if isinstance(node, Mapping) and set(node) == {"low", "high"}:
        return Axis(key, tuple(sorted(values)), "range")
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise UsageError(f"--vary {key}: not a numeric scenario key (it holds {node!r})")
    integer = isinstance(node, int)
    if integer and any(v != int(v) for v in values):
        raise UsageError(f"--vary {key}: an integer key; got {', '.join(map(str, values))}")
    return Axis(key, tuple(sorted(values)), "scalar", integer)


def _set_keys(overrides: Sequence[str]) -> set[str]:
    return {o.partition("=")[0].strip() for o in overrides}


def _couplings(axes: Sequence[Axis], tree: Mapping[str, Any]) -> list[Coupled]:
    varied = {a.key for a in axes}
    out = []
    for rule in COUPLING_RULES:
        if rule.key not in varied:
            continue
        if rule.coupled in varied:
            raise UsageError(f"--vary {rule.coupled}: it is coupled to {rule.key} ({rule.rule}); "
                             "vary one of the two")
        if rule.kind != "ratio":
            out.append(Coupled(rule))
            continue
        base = _lookup(tree, rule.key)
        base_v = (base["low"] + base["high"]) / 2 if isinstance(base, Mapping) else float(base)
        if base_v == 0:
            raise UsageError(f"--vary {rule.key}: the base value is 0, so the ratio to {rule.coupled} "
                             "is undefined")
        out.append(Coupled(rule, float(base_v), float(_lookup(tree, rule.coupled))))
    return out


def _point(axes: Sequence[Axis], values: Sequence[float], couplings: Sequence[Coupled]) -> SweepPoint:
    overrides: list[str] = []
    for a, v in zip(axes, values):
        t = a.text(v)
        overrides += [f"{a.key}.low={t}", f"{a.key}.high={t}"] if a.kind == "range" else [f"{a.key}={t}"]
        for c in couplings:
            if c.rule.key == a.key and c.factor is not None:
                overrides.append(f"{c.rule.coupled}={c.value(v)!r}")
    name = ",".join(f"{a.key}={a.text(v)}" for a, v in zip(axes, values))
    return SweepPoint(name, tuple(float(v) for v in values), tuple(overrides))


def plan_sweep(vary: Sequence[str], base_overrides: Sequence[str] = ()) -> SweepPlan:
    """The grid of ``--vary`` texts over the scenario with the ``--set`` overrides.

    Raises
    ------
    UsageError
        Bad ``--vary`` text, unknown or non-numeric key, a key also in ``--set``, two
        coupled keys both varied, more than :data:`MAX_AXES` axes.
    """
    if not vary:
        raise UsageError("--vary KEY=v1,v2,... is required (e.g. hand.finger_torque_limit=0.3,0.6)")
    if len(vary) > MAX_AXES:
        raise UsageError(f"at most {MAX_AXES} --vary keys (a 1-D or 2-D grid), got {len(vary)}")
    try:
        tree = load_scenario(None, list(base_overrides)).to_dict()
    except ScenarioError as exc:
        raise UsageError(f"--set: {exc}") from None
    parsed = [parse_vary(t) for t in vary]
    if len({k for k, _ in parsed}) != len(parsed):
        raise UsageError("--vary: the same key twice")
    axes = [_axis(k, v, tree) for k, v in parsed]
    fixed = _set_keys(base_overrides)
    for a in axes:
        clash = sorted(k for k in fixed if k == a.key or k.startswith(a.key + "."))
        if clash:
            raise UsageError(f"--vary {a.key}: --set {clash[0]}=... fixes it too; drop one of them")
    couplings = _couplings(axes, tree)
    points = [_point(axes, vals, couplings) for vals in itertools.product(*(a.values for a in axes))]
    return SweepPlan(tuple(axes), tuple(couplings), tuple(points))


def check_points(plan: SweepPlan, base_overrides: Sequence[str], cells: Sequence[tuple[str, str]]) -> None:
    """Every point's scenario must load (value ranges, consistency) for every cell
    ``(object, planner)``; an empty ``cells`` checks the scenario alone.  (The loader applies
    ``station/scenario_loading.py``'s RANGES and the scenario's own checks, e.g. reachable friction.)

    Raises
    ------
    UsageError
        ``--vary POINT: <the scenario's message>``.
    """
    for p in plan.points:
        for cell in cells or [None]:
            extra = [] if cell is None else [f"object_name={cell[0]}", f"planner={cell[1]}"]
            try:
                load_scenario(None, [*extra, *base_overrides, *p.overrides])
            except ScenarioError as exc:
                raise UsageError(f"--vary {p.name}: {exc}") from None
