# MER-class rocker-bogie rover with an actuated wheelbase: MER (mer.yaml) plus two slides.
extends: mer
name: mer_inch
description: >
  MER (configs/rovers/mer.yaml) with a position-controlled prismatic slide on each rocker's
  front arm, along the rocker's x axis, carrying the front steering bracket: the front wheels
  move +-0.15 m relative to the bogie wheels (wheelbase 0.95-1.25 m), so that one wheel group
  can anchor while the other is moved (inching). Everything else is MER's: 175 kg, six 0.26 m
  cleated wheels, four steered corner wheels, rocker differential, 1500:1 speed-looped motors.
source: >
  MER's figures as in mer.yaml. The actuated wheelbase follows the inching rovers of Orton,
  "Inching locomotion for planetary rover mobility", CMU-RI-TR-19-41 (2019) (docs/rovers.md:
  inching beats rolling in loose soil once slip exceeds ~20 %); the slide's stroke, force and
  rate are model assumptions, not a flight design.
notes: >
  Of each rocker's front-arm mass 0.5 kg is the slide link (the total stays 175.0 kg). The slide
  servos are PyBullet position motors capped at max_rate (their maxVelocity), and the coupled
  implicit step holds them like the steering servos (rover_assets.constrained_basis).
urdf: mer_inch
# the environments' default physics step [s]: braked wheels anchoring a slide's stroke hold at
# 1.25 ms as at 0.3125 ms (creep per stroke in a lunar trap at phi 30 deg, g 9.81: reach <= 7 mm,
# pull 5-67 mm against 5-55 mm); at MER's 2.5 ms their shear rings and the two front anchors
# slide back 0.2-0.3 m per pull stroke and SinkageEscapeInching-v0's inching fails
# (docs/environments.md)
physics_dt: 0.00125
mass:
  rocker: 6.0               # each side, with its front slide (0.5 kg)
slides:                     # wheelbase actuators (PyBullet POSITION_CONTROL on prismatic joints)
  joints: [left_front_slide_joint, right_front_slide_joint]
  max_force: 3000.0         # N
  max_rate: 0.05            # m/s
  limit: 0.15               # m, +- stroke
  position_gain: 0.5        # PyBullet positionGain
  velocity_gain: 1.0        # PyBullet velocityGain
  # mechanical / electrical power while the slide does positive work (motor, gearing and a
  # self-locking lead screw: holding a load and being pushed back draw nothing). A model
  # assumption: lead-screw linear actuators are ~0.2-0.5 efficient; electrical power is
  # max(F v, 0) / efficiency, part of the rover's propulsion energy
  efficiency: 0.35
