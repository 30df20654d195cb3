"""The workcell's box distances (ncgrasp.station.retrieval.workcell_boxes): analytic answers."""
import numpy as np
import pytest

pytest.importorskip("pydrake", reason="the workcell boxes are read from the model directives")

from ncgrasp.station.retrieval.workcell_boxes import WorkcellBoxes  # noqa: E402


def _tilted_box():
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return WorkcellBoxes(("b",), R[None], np.array([[0.5, -0.2, 0.1]]), np.array([[0.1, 0.2, 0.05]]))


def test_box_distance_outside_on_a_face_edge_corner_and_inside():
    boxes = _tilted_box()
    R, p, h = boxes.R_WB[0], boxes.p_WB[0], boxes.half[0]
    p_B = np.array([[0.3, 0.0, 0.0],            # 0.2 beyond the +x face
                    [0.13, 0.24, 0.0],           # beyond an edge: hypot(0.03, 0.04) = 0.05
                    [-0.13, -0.24, 0.09],        # beyond a corner: norm(0.03, 0.04, 0.04)
                    [0.05, 0.0, 0.0],            # inside: 0.05 from the +x face (nearest)
                    [0.0, 0.0, 0.0]])            # centre: the nearest face, z, 0.05 away
    expected = [0.2, 0.05, np.linalg.norm([0.03, 0.04, 0.04]), -0.05, -0.05]
    p_W = p_B @ R.T + p
    np.testing.assert_allclose(boxes.box_distance(0, p_W), expected, atol=1e-12)
    # any batch shape; one point at a time agrees to rounding (numpy's matmul of one point and
    # of a batch round differently in the last bit)
    grid = np.random.default_rng(3).uniform(-0.5, 0.9, (40, 7, 3))
    one = np.array([[boxes.box_distance(0, q) for q in row] for row in grid])
    np.testing.assert_allclose(boxes.box_distance(0, grid), one, rtol=0, atol=1e-15)
    assert np.ndim(boxes.box_distance(0, grid[0, 0])) == 0
    assert np.array_equal(boxes.signed_distance(grid), boxes.box_distance(0, grid))
