"""The hold-test lab: what the simulated hand really holds (issue 11).

The hand alone (same SDF, driver, contact model, time step and friction as
the station; palm welded at the world origin, so the palm frame H is W) and
one object floating at a database grasp's planned pose ``X_HO = X_OH^-1``, no
gravity. The hand closes exactly as a trial closes it
(:mod:`ncgrasp.station.closing.command`); then

- :mod:`ncgrasp.station.hold.realisation` records which flanges touch, how far each
  finger's contact patch lies from the planned contact, how far the object
  moved and whether everything is at rest;
- :mod:`ncgrasp.station.hold.protocol` loads the object from the closed state along
  14 palm-frame directions (1 weight for 1 s, then +2 weights/s until it slips
  more than 5 mm, at most 10 weights; the load itself: :mod:`ncgrasp.station.hold.push`);
- :mod:`ncgrasp.station.hold.lift` replays the station's hand-off from the bin floor
  to the fingers (the lift rig of ``ncgrasp lift-test``).

:mod:`ncgrasp.station.hold.setup` builds the lab's diagram and picks the grasps.
The command ``ncgrasp hold-test`` (:mod:`ncgrasp.experiments.labs.hold_test`) runs the
lab; :mod:`ncgrasp.experiments.labs.hold_report` turns its rows into ``summary.md``
and ``hold.png``.
"""
