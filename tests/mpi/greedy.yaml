# The paper's surface (data/scenes/paper_sim.yaml) with greedy picks from a 3 × 3 grid of
# candidates in two orientations, refined by the control law: the MPI tests' optimizer scene.
scene:
  mesh: ../../data/meshes/paper/surface.obj
models:
  frustum:
    receiver_fov_deg: [80, 80]
    emitter_divergence_deg: [60, 60]   # equal divergences: a circular cone
    pixels: [64, 64]
    pulse_width_ns: 5                  # R_c = z_min = 0.75 m
    nominal_range: 5
application:
  acceptable_view_angle_deg: 60
  decay: 0.01                          # mu (paper)
optimize:
  duration: 2
  max_sensors: 3
  refine: true
  bounds: {min: [0, 0, 2.5], max: [12, 12, 3.5]}
  candidate_grid: {model: frustum, box: {min: [2, 2, 3], max: [10, 10, 3]}, step: [4, 4, 0],
                   rotations_deg: [[180, 0, 0], [165, 0, 0]]}
sensors: []
