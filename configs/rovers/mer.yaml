# MER-class 6-wheel rocker-bogie planetary rover (scaled).
name: mer
description: >
  6-wheel rocker-bogie planetary rover of the Mars Exploration Rover class, 175 kg, six 0.26 m
  diameter cleated wheels, four steerable corner wheels, rocker differential, one DC motor +
  high-ratio gearbox per wheel.
source: >
  Published (docs/rovers.md): MER Spirit/Opportunity 174-185 kg, 6 x 0.26 m diameter wheels with cleats,
  rocker-bogie, 4 steered, <= 5 cm/s, ~100 W to drive. Lengths (wheelbase 1.10 m, track 1.10 m,
  ground clearance 0.30 m), the mass split and the motor figures are model assumptions (see
  docs/rovers.md), not flight values.
notes: >
  Wheel width 0.16 m. Grousers (cleats) as parameters only (the URDF wheel is a plain cylinder):
  16 cleats, 6 mm high, 3 mm thick (assumed), grouser ratio by the paper's eq. (43),
  mu = 16 * 0.003 / (2 pi 0.13) = 0.0588. Motor: a 25 mm, 20 W graphite-brush DC motor class on a
  28 V bus with a 1500:1 gear train of efficiency 0.6 (assumptions; high-ratio trains are below
  the ~0.8 single-stage default); no-load wheel speed 0.79 rad/s = 0.10 m/s, twice the nominal
  0.05 m/s. The rotor inertia reflected through 1500:1 (2.4 kg m^2) dwarfs the wheel's own
  (0.017 kg m^2): the coupling must carry it (MotorBank.reflected_inertia), on the wheel joint's
  relative coordinate: each rotor is its own link on the wheel's parent, geared to the wheel
  (`rotors`). Added to the wheel link instead it made each wheel a 2.4 kg m^2 flywheel on a light
  bogie / steering bracket, which the motors spun up against (the rover blew up at dt = 1/200).
  Hotel load 40 W assumed.
urdf: mer
chassis_link: base_link
drive: rocker_bogie
mass:
  total: 175.0
  chassis: 139.0
  rocker: 6.0               # each side
  bogie: 4.0                # each side
  steer: 1.0                # each steering bracket (4)
  wheel: 2.0                # each (6): 1.95 kg wheel link + 0.05 kg motor rotor link
geometry:
  wheelbase: 1.10           # front to rear axle, m
  track: 1.10               # m
  ground_clearance: 0.30    # m
nominal_speed: 0.05
avionics_power: 40.0
# the environments' default physics step for this rover [s]: at 5 ms the coupled step of the
# whole suspension keeps a small yaw ring at rest and a pitch wobble on slopes (braked on 12 deg:
# 14.5 cm downhill in 2 s; 9 mm at 2.5 ms), docs/environments.md
physics_dt: 0.0025
wheel_defaults:
  radius: 0.13              # m, shear radius (cleat tips)
  width: 0.16
  grouser_height: 0.006
  grouser_count: 16
  grouser_thickness: 0.003
  driven: true
wheels:
  - {name: left_front, joint: left_front_wheel_joint, link: left_front_wheel, side: left,
     steer_joint: left_front_steer_joint}
  - {name: left_middle, joint: left_middle_wheel_joint, link: left_middle_wheel, side: left}
  - {name: left_rear, joint: left_rear_wheel_joint, link: left_rear_wheel, side: left,
     steer_joint: left_rear_steer_joint}
  - {name: right_front, joint: right_front_wheel_joint, link: right_front_wheel, side: right,
     steer_joint: right_front_steer_joint}
  - {name: right_middle, joint: right_middle_wheel_joint, link: right_middle_wheel, side: right}
  - {name: right_rear, joint: right_rear_wheel_joint, link: right_rear_wheel, side: right,
     steer_joint: right_rear_steer_joint}
motor:
  preset: maxon_re25_like   # k_t 0.0235 N m/A, R 2.3 ohm, 28 V (assumed class figures)
  gear_ratio: 1500.0
  efficiency: 0.6
  I_max: 2.0
speed_loop:
  kp: 40.0
  ki: 400.0
  feedforward: true
steering:                   # position-controlled steering actuators (PyBullet POSITION_CONTROL)
  max_torque: 50.0          # N m
  max_rate: 0.5             # rad/s
  limit_deg: 100.0          # +- steering range
  position_gain: 0.5        # PyBullet positionGain
  velocity_gain: 1.0        # PyBullet velocityGain
suspension:
  passive_joints: [left_rocker_joint, right_rocker_joint, left_bogie_joint, right_bogie_joint]
differential:               # rocker differential (MER: differential bar over the body)
  type: gear                # PyBullet JOINT_GEAR: q_left + ratio * q_right = 0
  joints: [left_rocker_joint, right_rocker_joint]
  ratio: 1.0                # +1: the rocker angles stay opposite
  max_force: 20000.0        # N m, constraint torque limit
  erp: 0.2                  # position drift correction
rotors:                     # each motor rotor is a link geared to its wheel (JOINT_GEAR)
  gear_ratio: 100.0         # qdot_rotor = 100 qdot_wheel; rotor link axle inertia J_r N^2 / 100^2
  max_force: 10000.0        # N m
  erp: 0.0
