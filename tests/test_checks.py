"""The shared value checks (ncgrasp.planning.checks) and the settings that use them."""
import math

import pytest

from ncgrasp.planning.checks import check_count, check_in_range, check_nonneg, check_positive


def test_bounds_and_non_numbers():
    check_positive("a", 1e-300)
    check_positive("a", math.inf)
    check_nonneg("a", 0.0)
    check_in_range("a", -1.0, -1.0, 1.0)
    check_count("a", 3.0)
    for call in (lambda: check_positive("x.y", 0.0), lambda: check_positive("x.y", math.nan),
                 lambda: check_positive("x.y", math.inf, finite=True), lambda: check_nonneg("x.y", -1e-12),
                 lambda: check_nonneg("x.y", math.inf, finite=True), lambda: check_in_range("x.y", 1.5, -1, 1),
                 lambda: check_in_range("x.y", math.nan, -1, 1), lambda: check_count("x.y", 2.5),
                 lambda: check_count("x.y", 0, low=1)):
        with pytest.raises(ValueError, match="^x.y must"):
            call()
    with pytest.raises(KeyError):
        check_positive("x.y", -1.0, error=KeyError)


@pytest.mark.parametrize("make, field", [
    ("support", "max_overlap"), ("support", "sweep_samples"), ("closing", "angle_step"),
    ("closing", "refine_iters"), ("executable", "point_spacing"), ("executable", "approach_distance")])
def test_settings_name_the_field_they_refuse(make, field):
    from ncgrasp.planning.grasp.kinematic_closing import ClosingParams
    from ncgrasp.planning.grasp.support import SupportParams

    if make == "executable":
        pytest.importorskip("pydrake", reason="retrieval needs Drake")
        from ncgrasp.station.retrieval.executable import ExecutableConfig as cls
    else:
        cls = SupportParams if make == "support" else ClosingParams
    bad = {"sweep_samples": 1.5, "refine_iters": -1}.get(field, -1.0)
    with pytest.raises(ValueError, match=f"^{cls.__name__}.{field} must"):
        cls(**{field: bad})
    cls()
