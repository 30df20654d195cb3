# Workcell of the ncgrasp station: floor, bin and drop tray, all welded to the world.
# World frame W: floor top at z = 0; the robot's base starts at the origin facing +x
# (robot.dmd.yaml). The bin's inner floor centre (bin::bin_origin) is 0.75 m in front
# of the base, 0.40 m above the floor; the tray (tray::tray_origin) is beside the bin,
# within the UR5's reach from the same base pose.
directives:
- add_model:
    name: floor
    file: package://ncgrasp_models/workcell/floor.sdf
- add_weld:
    parent: world
    child: floor::floor
- add_model:
    name: bin
    file: package://ncgrasp_models/workcell/bin.sdf
- add_weld:
    parent: world
    child: bin::bin_origin
    X_PC:
      translation: [0.75, 0.0, 0.40]
- add_model:
    name: tray
    file: package://ncgrasp_models/workcell/tray.sdf
- add_weld:
    parent: world
    child: tray::tray_origin
    X_PC:
      translation: [0.45, -0.52, 0.40]
