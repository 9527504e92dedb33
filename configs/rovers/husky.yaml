# Husky-class 4-wheel skid-steer research rover.
name: husky
description: >
  4-wheel skid-steer research rover of the Clearpath Husky class, 50 kg, rigid chassis (no
  suspension), one DC motor + gearbox per wheel.
source: >
  Clearpath Husky URDF and spec sheet (docs/rovers.md): wheel r 0.1651 m, width 0.1143 m, wheelbase
  0.512 m, track 0.571 m, top speed 1.0 m/s, 24 V 20 Ah battery; wheel mass 2.637 kg (Husky URDF);
  ground clearance 0.13 m. Chassis mass chosen so the total is 50.0 kg (the brief's ~50 kg).
notes: >
  The real Husky has one motor per side chained to both wheels; here each wheel has its own motor
  (the per-side current limit 2 x 15 A). Motor: Magmotor-S28-like 24 V brushed DC; the 28:1
  reduction is an assumption chosen so that the no-load wheel speed (7.79 rad/s = 1.29 m/s) is
  1.29x the 1.0 m/s top speed; gearbox efficiency 0.8 (a common combined default; docs/rovers.md);
  hotel load 40 W assumed (on-board computer and sensors).
urdf: husky                 # wtim_gym/assets/rovers/husky.urdf
chassis_link: base_link     # PyBullet base (link index -1)
drive: skid_steer
mass:                       # kg; total must equal the URDF within 1 % (tested)
  total: 50.0
  chassis: 39.452
  wheel: 2.637              # each
geometry:                   # m
  wheelbase: 0.512
  track: 0.571
  ground_clearance: 0.13
nominal_speed: 1.0          # m/s
avionics_power: 40.0        # W, constant hotel load
wheel_defaults:
  radius: 0.1651            # m, shear radius (tyre, no grousers)
  width: 0.1143             # m
  grouser_height: 0.0       # m
  grouser_count: 0
  grouser_thickness: 0.0    # m
  driven: true
wheels:                     # joint = continuous wheel joint (axle = link y); link = wheel link
  - {name: front_left, joint: front_left_wheel_joint, link: front_left_wheel, side: left}
  - {name: front_right, joint: front_right_wheel_joint, link: front_right_wheel, side: right}
  - {name: rear_left, joint: rear_left_wheel_joint, link: rear_left_wheel, side: left}
  - {name: rear_right, joint: rear_right_wheel_joint, link: rear_right_wheel, side: right}
motor:
  preset: magmotor_s28_like # k_t 0.11 N m/A, R 0.32 ohm, 24 V (docs/rovers.md)
  gear_ratio: 28.0
  efficiency: 0.8
  I_max: 15.0               # A per motor
speed_loop:
  kp: 3.0                   # V per rad/s of wheel speed error
  ki: 30.0                  # V per rad of integrated error
  feedforward: true
