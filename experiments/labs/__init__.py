"""The lab commands and their reports: ``ncgrasp hold-test`` (the hand alone in free space,
loaded in 14 directions; ``hold_report``, ``hold_goals``), ``lift-test`` (a campaign's executed
grasps replayed on the lift rig), the cells both read (``cells``), and ``piece-fill``."""
