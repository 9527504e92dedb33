# wtim_gym/HillsideTraversal-v0: the documented defaults (the class docstring is the specification).
# Load with gym.make("wtim_gym/HillsideTraversal-v0", config="hillside_traversal") or a path; keyword
# arguments override it. Units SI; angles in degrees where the key says so (grade_range_deg,
# direct_grade_range_deg; tip_angle is in degrees too).
name: hillside_traversal
env_id: wtim_gym/HillsideTraversal-v0
description: Reach a goal up and across a 15-17 deg hillside with slippery LETE patches on the least energy per metre.
rover: husky
control: speed
drive_interface: twist
command_rate_limit: 2.0
control_rate: 10.0
physics_dt: null          # s; null: the rover's (configs/rovers: 5 ms)
gravity: 9.80665
observation: proprioceptive   # "terrain" adds the 9 x 9 patch of heights and sinkage indices
terrain_observation: {cells: 9, spacing: 0.5, ahead: 1.0, height_noise: 0.0, sinkage_noise: 0.0}
domain_randomization: false
reward: {w_progress: 3.0, w_energy: 1.0, w_success: 10.0, w_fail: 10.0}
ground_soil: paper_table2_dry_sand
patch_soil: wong_lete_sand
grade_range_deg: [15.0, 17.0]
direct_grade_range_deg: [7.0, 9.0]
goal_distance: 10.0
n_patches: 4
n_patches_on_line: 1
patch_half_length_range: [2.0, 3.0]
patch_half_width_range: [1.0, 1.5]
goal_radius: 0.5
tip_angle: 50.0
slide_limit: 1.0
stuck_time: 10.0
stuck_distance: 0.1
terrain_size: [12.0, 16.0]
terrain_spacing: 0.1
memory: {dig_rate: 0.002, dig_slip0: 0.2, max_dig: 0.3, spoil_length: 1.0, compaction: false}
