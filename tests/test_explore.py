"""The Jupyter explorer: a widget change re-solves and redraws, as a user's slider would."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ipywidgets")

import fivelink as fl  # noqa: E402
from fivelink.explore import angles_from_direction, direction_from_angles  # noqa: E402


def test_direction_angles_round_trip():
    for d in ([1.0, 0.0, 0.0], [-0.6, 0.0, 0.8], [0.3, -0.5, 0.81]):
        d = np.array(d) / np.linalg.norm(d)
        np.testing.assert_allclose(direction_from_angles(*angles_from_direction(d)), d, atol=1e-12)


def test_slider_changes_the_solution_and_the_scene(paths):
    ex = fl.explore(paths, "key-pinch")
    first = ex.outcome
    assert first.ok and "FPL" in ex.table.value and "<iframe" in ex.scene.value
    page0, table0 = ex.scene.value, ex.table.value
    ex.controls["ip_fe"].value = 45.0  # as a user moving the slider
    assert ex.outcome is not first and ex.outcome.ok
    assert ex.outcome.solution.problem.q[4] == pytest.approx(np.radians(45.0))
    assert not np.allclose(ex.outcome.solution.forces, first.solution.forces)
    assert ex.scene.value != page0 and ex.table.value != table0
    # paralysing FPL (the only IP flexor) makes the pinch impossible, said in the table
    ex.controls["without"].value = ("FPL",)
    assert not ex.outcome.ok and "cannot be balanced" in ex.table.value
    ex.controls["without"].value = ()
    ex.controls["load"].value = 20.0
    assert ex.outcome.ok and ex.outcome.load_n == 20.0
    ex.controls["criterion"].value = "squared-force"
    assert ex.outcome.solution.problem.criterion.name == "squared-force"
    assert len(ex.history) == 6
