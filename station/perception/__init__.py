"""Eye-in-hand RGBD perception of the object in the bin (issue 13).

``config`` (the scenario's typed ``perception`` section), ``camera`` (the
RgbdSensor in the station), ``noise`` (stereo depth noise), ``cloud`` (depth ->
points, the bin's inside), ``look`` (the look pose), ``registration`` (global
search + ICP + polish), ``symmetry`` (errors modulo symmetry), ``step`` (the
trial's perceive step). Described in docs/station.md, measured in
docs/results/perception.md.
"""
