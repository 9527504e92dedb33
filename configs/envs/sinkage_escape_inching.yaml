# wtim_gym/SinkageEscapeInching-v0: the documented defaults that differ from sinkage_escape.yaml
# (docs/environments.md, the class docstring); every other key is SinkageEscape-v0's.
# Load with gym.make("wtim_gym/SinkageEscapeInching-v0", config="sinkage_escape_inching") or a
# path; keyword arguments override it.
name: sinkage_escape_inching
env_id: wtim_gym/SinkageEscapeInching-v0
description: >-
  MER with an actuated wheelbase (mer_inch) dug into a soft, short lunar-soil trap in which full
  throttle digs in; inching gets it out every time.
rover: mer_inch
physics_dt: null          # s; null: the rover's (mer_inch: 1.25 ms)
trap_soil: lunar_nominal
trap_n1: 2.0
trap_length: 3.0
exit_grade: 0.5
exit_margin: 0.3
