"""One bin-picking trial in the Drake station (:func:`run_trial`), step by step.

Modules
-------
run
    :func:`run_trial` (draw, settle, perceive, plan, execute, classify) and
    :func:`settle_for_perception`.
rig
    :class:`TrialRig`: the station's diagram, its contexts and the planner, built once
    per process and configuration (:func:`get_rig`, keyed by :func:`rig_key`).
draws
    The trial's random parameters from its seed, and the rig's reset to them.
stepping
    Advancing the simulator with divergence checks.
database_loading
    The scenario's grasp database (its file, or the user cache), cached per process.
phases, execution
    The pick's phase times; its closing command, timeline and simulation.
outcome, classify
    The outcome from the simulated state (hold monitor, delivery region); the
    classification rules (:class:`Outcome`, slip summary, ``classify``).
result
    :class:`TrialResult`, the JSON-friendly record of one trial.
physics
    The object's drawn physical parameters (friction, mass) set on the plant.

What callers use is exported here: ``run_trial``, ``settle_for_perception``,
``TrialResult``, ``TrialRig``, ``get_rig``, ``rig_key``, ``load_database``, ``Outcome``.
"""
from ncgrasp.station.trial.classify import Outcome
from ncgrasp.station.trial.database_loading import load_database
from ncgrasp.station.trial.result import TrialResult
from ncgrasp.station.trial.rig import TrialRig, get_rig, rig_key
from ncgrasp.station.trial.run import run_trial, settle_for_perception

__all__ = ["run_trial", "settle_for_perception", "TrialResult", "TrialRig", "get_rig", "rig_key",
           "load_database", "Outcome"]
