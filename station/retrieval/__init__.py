"""Bin-aware grasp retrieval (issue 23): which grasps of a database the robot can
execute for a perceived object pose (:mod:`.executable`), the geometry it uses
(:mod:`.workcell_boxes`, :mod:`.hand_points`, :mod:`.reach`), its exact reference
(:mod:`.reference`) and the coverage measurement over settled poses (:mod:`.coverage`)."""
