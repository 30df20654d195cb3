"""One object × planner cell of the hold and lift rigs: its scenario and its grasp database.

Shared by ``ncgrasp hold-test`` (:mod:`ncgrasp.experiments.labs.hold_test`) and
``ncgrasp lift-test`` (:mod:`ncgrasp.experiments.labs.lift_test`); bad input is a
one-line :class:`~ncgrasp.experiments.errors.UsageError`.
"""
from __future__ import annotations

from ncgrasp.experiments.errors import UsageError
from ncgrasp.planning.grasp.database import DatabaseError
from ncgrasp.station.scenario import ScenarioError, load_scenario
from ncgrasp.station.trial.database_loading import load_database


def cell_scenario(object_name: str, planner: str, overrides):
    """The default scenario for ``object_name`` × ``planner`` with the ``key=value`` overrides."""
    try:
        return load_scenario(None, [f"object_name={object_name}", f"planner={planner}", *overrides])
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None


def cell_database(scenario):
    """The grasp database of the scenario's cell (the user cache, or its ``grasp_db``)."""
    try:
        return load_database(scenario)
    except (DatabaseError, OSError, ValueError) as exc:
        raise UsageError(f"{scenario.object_name}/{scenario.planner}: cannot load the grasp database: {exc}") from None
