"""The exclusive CPU timers of ``ncgrasp bench-profile`` (experiments/bench/profile.py)."""
from __future__ import annotations

import time

import pytest

from ncgrasp.experiments.bench.profile import PARTS, ExclusiveTimers


def _spin(seconds: float) -> None:
    t0 = time.process_time()
    while time.process_time() - t0 < seconds:
        pass


def test_a_part_excludes_the_wrapped_parts_it_calls():
    """outer spins 0.05 s itself and calls inner, which spins 0.1 s: outer's part gets only
    its own time, inner's its own, and the calls are counted per part."""
    timers = ExclusiveTimers()
    inner = timers.wrap("inner", lambda: _spin(0.1))

    def outer_body():
        _spin(0.05)
        inner()

    outer = timers.wrap("outer", outer_body)
    outer()
    outer()
    assert timers.calls == {"inner": 2, "outer": 2}
    assert timers.seconds["inner"] == pytest.approx(0.2, abs=0.02)
    assert timers.seconds["outer"] == pytest.approx(0.1, abs=0.02)


def test_every_part_names_an_existing_function():
    """Each PARTS entry resolves to a callable (a renamed method would silently drop a part)."""
    import importlib

    for part, module, cls, names in PARTS:
        owner = importlib.import_module(module)
        owner = getattr(owner, cls) if cls else owner
        for name in names:
            assert callable(getattr(owner, name, None)), f"{part}: {module}.{cls or ''}.{name}"


def test_advance_calls_are_logged_with_their_simulated_interval_and_own_cpu():
    """A fake simulator's AdvanceTo that spins 0.05 s itself and calls a wrapped 0.05 s callback:
    the log holds the simulated interval of each call and only the stepping's own CPU."""
    timers = ExclusiveTimers()
    callback = timers.wrap("python system", lambda: _spin(0.05))

    class Context:
        t = 0.0

        def get_time(self):
            return self.t

    class Sim:
        ctx = Context()

        def get_context(self):
            return self.ctx

        def AdvanceTo(self, t):  # noqa: N802 - Drake's name
            _spin(0.05)
            callback()
            self.ctx.t = t

    step = timers.wrap("drake stepping", Sim.AdvanceTo, advance=True)
    sim = Sim()
    step(sim, 0.1)
    step(sim, 0.3)
    assert [(a, b) for a, b, _ in timers.advances] == [(0.0, 0.1), (0.1, 0.3)]
    assert sum(c for *_, c in timers.advances) == pytest.approx(0.1, abs=0.02)


def test_stepping_by_phase_sums_each_phase_in_timeline_order():
    from ncgrasp.experiments.bench.profile import TRIAL_PHASES, stepping_by_phase

    phases = {"settled": 1.0, "close": 2.0, "closed": 3.5, "lifted": 4.0, "turned": 5.0, "arrive": 7.0,
              "open": 7.3, "end": 8.0}
    advances = [(0.0, 0.5, 1.0), (0.5, 1.0, 1.0), (1.0, 2.0, 0.5), (2.0, 3.5, 6.0), (7.3, 8.0, 0.25)]
    rows = stepping_by_phase(advances, phases)
    assert [r[0] for r in rows] == [label for label, _ in TRIAL_PHASES]
    got = {label: (sim, cpu) for label, sim, cpu in rows}
    assert got["drop, settle, look"] == (1.0, 2.0) and got["to pregrasp, approach"] == (1.0, 0.5)
    assert got["closing"] == (1.5, 6.0) and got["open, release"] == (pytest.approx(0.7), 0.25)
    assert got["transport"] == (0.0, 0.0)
    # a trial without a pick (no plan): everything is the settle phase
    assert stepping_by_phase([(0.0, 2.0, 3.0)], {"settled": 2.0}) == [("drop, settle, look", 2.0, 3.0),
                                                                       ("to pregrasp, approach", 0.0, 0.0)]


def test_phase_of_and_pick_snapshots_spread_over_each_phase():
    from ncgrasp.experiments.bench.profile import phase_of, pick_snapshots

    phases = {"settled": 1.0, "close": 2.0, "closed": 3.5}
    assert phase_of(0.3, phases) == "drop, settle, look" and phase_of(1.0, phases) == "to pregrasp, approach"
    assert phase_of(9.0, phases) == "lift"
    snaps = [(0.25 * i, f"ctx{i}") for i in range(20)]    # t = 0 .. 4.75 s
    picks = pick_snapshots(snaps, phases, 2)
    labels = [label for label, _, _ in picks]
    assert labels == sorted(labels, key=labels.index) and [t for _, t, _ in picks] == sorted(t for _, t, _ in picks)
    per = {label: [t for lab, t, _ in picks if lab == label] for label in set(labels)}
    assert per["drop, settle, look"] == [0.0, 0.75] and per["closing"] == [2.0, 3.25]
    assert per["lift"] == [3.5, 4.75]                      # first and last saved state of the phase
    assert all(len(v) <= 2 for v in per.values())
    one = pick_snapshots(snaps, phases, 1)
    assert [t for _, t, _ in one] == [0.0, 1.0, 2.0, 3.5]
