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
