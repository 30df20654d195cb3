<?xml version="1.0"?>
<!-- Omni-directional mobile base of the ncgrasp station (hand-written).
     A planar joint (x, y, yaw about world z) connects the world to base_link;
     base_link's frame is at the centre of the footprint on the floor, +x forward.
     Footprint 0.60 x 0.50 m, chassis 0.30 m tall, 60 kg (a Dorabot-class
     omni base with batteries). The planar joint is unactuated here: the base
     does not move during a trial (the station holds it with the joint's default
     position); the three base joints are kept so that the base pose is part of
     the robot's configuration. -->
<robot name="mobile_base">
  <link name="world"/>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="60.0"/>
      <!-- solid box 0.60 x 0.50 x 0.30 m: I = m (b^2 + c^2) / 12 -->
      <inertia ixx="1.7" ixy="0" ixz="0" iyy="2.25" iyz="0" izz="3.05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><box size="0.60 0.50 0.30"/></geometry>
      <material name="base_grey"><color rgba="0.3 0.3 0.32 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <!-- 1 cm above the floor: the base floats on its (unmodelled) omni wheels -->
      <geometry><box size="0.60 0.50 0.28"/></geometry>
    </collision>
  </link>
  <joint name="base_planar" type="planar">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
</robot>
