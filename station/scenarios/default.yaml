# Default scenario of the ncgrasp bin-picking station (station/scenario.py).
# Every key must be present here; user files and `--set key.sub=value`
# overrides replace values key by key. SI units (m, kg, s, N, N m, rad)
# unless a key says `_deg`.

object_name: bottle        # one of duck, bottle, doralogo, box, cylinder
planner: nc                # whose grasp database to use: nc | random
seed: 0                    # default trial seed (the CLI's --seed overrides it)
grasp_db: null             # a grasp database file; null = the user cache (ncgrasp.planning.grasp.database_cache)

plant:
  time_step: 0.004                       # s, discrete MultibodyPlant step (same outcomes as 0.002 on the bench seeds, ~2x faster: experiments/bench/trial.py)
  contact_model: hydroelastic_with_fallback  # point | hydroelastic_with_fallback | hydroelastic (point contact lets a resting box chatter: one point per pair)
  discrete_contact_approximation: lagged # SAP family: sap | lagged | similar
  penetration_allowance: 0.001           # m, sets point-contact stiffness for bodies without compliance
  stiction_tolerance: 0.0001             # m/s, regularized-friction slip speed
  hydroelastic_modulus: 5.0e+6           # Pa, compliant hydroelastic modulus of object and hand (hydroelastic models only)
  hydroelastic_resolution: 0.01          # m, resolution hint for tessellated compliant / rigid geometry
  hunt_crossley_dissipation: 5.0         # s/m, contact dissipation of object, hand, bin, tray, floor (hydroelastic models only)
  hand_chain_contact: filtered           # filtered | all: the simulation skips hand body pairs of one finger chain that cannot touch within the joint limits (station/self_contact.py; the same contact forces)

workcell:
  base_x: 0.0              # m, base position in world while picking (fixed)
  base_y: 0.0              # m
  base_yaw_deg: 0.0        # deg
  lifter_height: 0.30      # m, lifter joint value at start (IK may move it)
  park_arm: [3.14159, -1.9, -1.6, -1.2, 1.5708, 0.0]   # rad, arm pose while the object settles and where a trial starts (palm 0.57 m above the bin, looking down)

object:
  drop_xy_halfwidth: 0.04    # m, drop point uniform in a square of this half-width about the bin centre
  drop_height: 0.06          # m, clearance of the object's lowest point above the bin floor at release
  drop_orientation: uniform  # uniform (random rotation) | upright (random yaw only)
  friction: {low: 0.5, high: 0.7}     # Coulomb friction coefficient object-finger (static = dynamic)
  mass_scale: {low: 0.9, high: 1.1}   # object mass = nominal mass x this draw
  settle_time: 1.0           # s simulated after the drop at least, robot parked
  settle_max_time: 3.0       # s, ... and then until the object is at rest (settle_speed), at most this long
  settle_speed: 0.01         # m/s (and rad/s x 0.1 m): the object counts as at rest below this speed
  settle_damping: 20.0       # 1/s, viscous settling aid on the object during the settle phase only (0 = off)

perception:
  mode: rgbd                     # rgbd: the hand camera looks at the bin, the pose comes from the depth image | truth_noise: true pose + the Gaussian noise below (arm stays parked)
  position_noise_std: 0.002      # m, truth_noise only: per-axis Gaussian noise of the perceived position
  rotation_noise_std_deg: 1.0    # deg, truth_noise only: angle of a random-axis rotation perturbing the perceived orientation
  camera:                        # eye-in-hand RGBD camera on the palm (frame dora_hand::camera: the manufacturer's bracket, models/real_hand.py)
    width: 424                   # px (a D4xx-class wrist camera's 424 x 240 depth mode)
    height: 240                  # px
    fov_x_deg: 87.0              # deg, horizontal field of view
    fov_y_deg: 58.0              # deg, vertical field of view
    depth_min: 0.10              # m, nearer surfaces give no depth
    depth_max: 1.00              # m, farther surfaces give no depth
  noise:                         # depth noise (station/perception/noise.py)
    model: stereo                # stereo | none (ideal depth, for tests)
    sigma_at_1m: 0.005           # m, Gaussian depth noise sigma(z) = this * z^2 (z in m): 0.9 mm at 0.42 m
    grazing_start_deg: 70.0      # deg, incidence angle (ray vs surface normal) where dropouts start ...
    grazing_full_deg: 85.0       # deg, ... rising linearly to certain dropout here
  look:                          # look pose: camera straight above the bin, optical axis down, image right along the bin's x
    height: 0.42                 # m, camera above the bin's inner floor (walls are 0.15 m high)
    offset_x: 0.0                # m, look point on the bin floor, bin frame
    offset_y: 0.0                # m
    yaw_deg: 0.0                 # deg, image right = the bin's +x turned by this about the vertical
  registration:                  # station/perception/registration.py
    backend: small_gicp          # ICP library: small_gicp | open3d (optional, for the comparison only; docs/results/perception.md)
    model_points: 3000           # points sampled evenly on the object mesh (fixed seed)
    voxel_coarse: 0.005          # m, scene voxel size of the global search
    voxel_fine: 0.002            # m, scene voxel size of the ICP refinement
    yaw_steps: 12                # yaw hypotheses per resting orientation in the global search
    keep_hypotheses: 3           # best coarse hypotheses refined
    inlier_distance: 0.003       # m, a scene point this close to the posed model is an inlier
    min_points: 60               # fewer object points after the crop: fail_perception
    min_fitness: 0.7             # inlier fraction below this: fail_perception
    max_rmse: 0.0025             # m, inlier RMSE above this: fail_perception
    crop_margin: 0.004           # m, points this close to the bin floor or walls are removed

hand:
  finger_torque_limit: {low: 0.25, high: 0.25}  # N m, per finger joint: the PD output is clipped at +-this (the micro-gearmotor's instantaneous gearbox limit, 2.5 kg cm = the SDF's effort; docs/models.md#grip-budget)
  kp: 2.0                 # N m/rad, finger joint PD stiffness
  kd: 0.02                # N m s/rad, finger joint PD damping
  preshape_open: 0.3      # rad, approach pre-shape = the grasp's q_hand opened by this much per joint (a bin has no room for the fully splayed q_open)
  close_overshoot: 0.6    # rad, closing target = q_hand + this (so the torque limit, not the target, sets the force)
  close_time: 0.5         # s allowed for closing before lifting
  open_time: 0.5          # s allowed for opening at the tray
  spin_angle: 0.0         # rad, held angle of the spin joints finger_{left,right}_back_joint (0: left and right bend toward middle, the driver's three-finger gesture); the grasp databases are planned with it
  closing: guarded        # how the hand closes on a grasp: guarded (sensor-guarded, below; more faithful by the hold test: docs/results/hold_test.md) | pd (soft PD to q_hand + close_overshoot for close_time)
  guarded:                # the sensor-guarded closing (station/closing), as the real hand closes on its tactile sensors
    close_speed: 0.15       # rad/s, joint reference speed from the pre-shape until creep_band before the planned angles (all joints arrive together); contacts come early too, so it is the impact speed (1 rad/s: 17 N flange transients)
    creep_speed: 0.15       # rad/s, ... within creep_band and beyond the planned angles (up to close_overshoot): fingertip ~1.3 cm/s at impact
    creep_band: 0.1         # rad
    contact_threshold: 0.2  # N, tactile normal force at which a flange reports contact (its joint and the proximal ones of its finger latch)
    track_kp: 10.0          # N m/rad, servo position stiffness while tracking the reference and holding a latched angle (clipped at the torque limit)
    track_kd: 0.05          # N m s/rad
    squeeze_torque: 0.2     # N m, per-joint bound on the balanced squeeze (2 kg cm, the gearbox datasheet's limit for instantaneous torque of the lower-ratio versions; hand.finger_torque_limit leaves the hold its margin; docs/models.md#grip-budget)
    squeeze_friction: 0.5   # largest friction coefficient the squeeze's force optimisation may count on (also at most object.friction.low); it uses the least that balances, x1.1
    squeeze_ramp: 0.2       # s, the squeeze ramps in over this once every finger touches
    squeeze_hold_kp: 1.0    # N m/rad, latched joints' position stiffness once the squeeze is in (ramps from track_kp); 0 = the squeeze torque alone. 1, not 10: the lift rig lifts 45 of 99 executed grasps vs 13, the free-space lab holds as many (docs/results/hold_closing.md#the-lift-rig)
    steady_tolerance: 0.05  # N, closing ends when no flange's normal force changes by more than this ...
    steady_time: 0.1        # s, ... for this long after the ramp
    timeout: 3.5            # s, closing ends at the latest this long after it started
  systems: fast             # the hand's Python systems: fast (vectorised tactile sensor, driver sampled at 250 Hz with held torques) | reference (per-face tactile loop, driver torques on every query: the pre-issue-25 station, for bench-trial's side-by-side runs)

arm:
  kp: 2000.0        # N m/rad, UR5 joint PD stiffness (plant-level, with gravity compensation)
  kd: 100.0         # N m s/rad
  lifter_kp: 20000.0  # N/m
  lifter_kd: 2000.0   # N s/m
  base_kp: 50000.0    # N/m: holds the base's x, y (PD as applied generalized force)
  base_kd: 5000.0     # N s/m
  base_yaw_kp: 3000.0 # N m/rad: base yaw PD (turns the robot towards the tray)
  base_yaw_kd: 300.0  # N m s/rad

trajectory:
  velocity_scale: 0.5       # fraction of the UR5's published joint speed limits used by ruckig
  max_acceleration: 4.0     # rad/s^2 (m/s^2 for the lifter), ruckig acceleration limit per joint
  max_jerk: 40.0            # rad/s^3 (m/s^3), ruckig jerk limit per joint
  approach_distance: 0.08   # m, pregrasp stand-off along the hand's approach axis (straight-line approach)
  lift_height: 0.28         # m, straight-up lift after closing (bin walls are 0.15 m high; fingertips hang below the object)
  drop_height: 0.12         # m, height of the object's centre of mass above the tray floor at release
  cartesian_steps: 12       # IK samples along a straight approach / lift segment
  sample_dt: 0.01           # s, sampling of ruckig trajectories into a PiecewisePolynomial
  hold_time: 0.3            # s, pause after the hand stops at the tray before opening
  base_yaw_velocity: 0.8    # rad/s, ruckig limits of the mobile base's turn towards the tray
  base_yaw_acceleration: 1.5  # rad/s^2
  base_yaw_jerk: 8.0        # rad/s^3

ik:
  num_seeds: 2                    # random restarts besides the current configuration
  position_tolerance: 0.0005      # m, half-width of the box around the palm's target position (|error| <= 0.87 mm)
  orientation_tolerance_deg: 0.25 # deg, max rotation error of the palm
  min_distance: 0.002             # m, minimum distance robot-environment (hand vs object filtered)
  influence_distance: 0.03        # m, pairs farther apart are ignored by the distance constraint
  hand_probe: true                # skip the IK of grasp poses where the hand alone penetrates the bin/tray/floor (station/hand_probe.py; same decisions, less time)

selection:
  ranking_metric: expanded_l1     # ONE rule for both planners: NC (expanded-cone) Ferrari-Canny L1 epsilon, best first
  database_grasps: 3000           # valid grasps in each cached database (same for both planners; ignored with grasp_db): a bin hides most of an object's grasps (docs/station.md: coverage of the settled poses vs size)
  max_approach_z: 0.3             # keep grasps whose approach axis (palm frame +z) has world z-component <= this (-0.9 = top grasps only)
  non_force_closure: last         # executable grasps whose score is 0 (not in force closure): last = tried after every force-closure grasp, ordered by the same wrench space's volume (the paper's planner discards only grasps without three contacts) | drop = never tried (counted as unrankable)
  database_support: resting_planes  # resting_planes: both planners keep only grasps whose hand clears the floor (retrieval.max_overlap) on one of the object's resting planes, approaching from above (max_approach_z), in the pre-shape at the grasp and the pregrasp, along the closing sweep and at the planned angles (planning/grasp/support.py) | none: free-space databases

retrieval:                        # bin-aware retrieval (station/retrieval/search.py): check EVERY grasp, rank the executable ones, then IK in that order
  max_overlap: 0.003              # m, largest overlap of any hand collision surface with the bin, tray or floor (pre-shape, closing sweep, planned angles, approach); also the planner's finger-bin floor tolerance. Argued in station/retrieval/executable.py (ExecutableConfig)
  point_spacing: 0.002            # m, sample spacing on the hand's collision surfaces (covering radius 1.5 mm: the check certifies max_overlap minus it)
  sweep_resolution: 0.002         # m, the closing sweep and the approach are sampled so no hand point moves more than this between samples
  time_budget_s: 10.0             # s of CPU for IK + trajectories, charged deterministically per IK solve (ik_solve_cost_s each), so a seed gives the same trial on any machine load
  ik_solve_cost_s: 0.02           # s, CPU charged per IK solve of the pick planner (a solve from up to 1 + ik.num_seeds starts): its planning CPU per solve, median over trials (docs/station.md)

thresholds:
  slip_distance: 0.015       # m, object displacement in the hand frame beyond which a delivery is "with sliding"
  slip_angle_deg: 10.0       # deg, rotation in the hand frame beyond which a delivery is "with sliding"
  loss_distance: 0.05        # m, displacement in the hand frame at which the object counts as lost
  delivery_half_x: 0.15      # m, delivered = object origin within +-this along the tray frame's x (inner floor 0.30 m, models/workcell/tray.sdf)
  delivery_half_y: 0.125     # m, ... and within +-this along its y (inner floor 0.25 m)
  delivery_max_height: 0.15  # m, ... and below this height above the tray floor
  max_speed: 20.0            # m/s, any body faster than this (or NaN) = diverged simulation -> error
