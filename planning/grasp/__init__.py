"""Grasp synthesis: the hand, the closing, the planners and their databases.

* :mod:`.hand` — the Dora Hand's kinematics and collision geometry, read from
  the station's SDF (the only module here that imports pydrake, lazily, to parse it)
* :mod:`.kinematic_closing` — the planner's kinematic closing model (fingers close until
  contact; the station's closing controller is ``ncgrasp.station.closing``)
* :mod:`.mesh_geometry`, :mod:`.mesh_checks` — closest points, signed distance
  grids; mesh validation and loading
* :mod:`.sampler` — :class:`~.sampler.GraspSampler`, shared by both planners
  (one overridable step, ``propose``)
* :mod:`.nc_planner`, :mod:`.random_planner` — the NC and GraspIt!-style planners
* :mod:`.database` — the grasp database file format; :mod:`.database_cache` — its
  per-user cache (built on first use)
"""
