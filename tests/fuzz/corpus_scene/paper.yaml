# The paper's simulation (Section V-B, Fig. 9-11), sized for its speed limits: a sensor moves
# at most w_max · 90 s = 4.5 m, so the surface is 12 × 12 m. Seven sensors with a conical
# frustum region (60° emitter cone inside an 80° receiver pyramid, z ∈ [0.75, 5] m) start
# clustered in the central third, looking down; the control law spreads them.
# Run: flashcov optimize data/scenes/paper_sim.yaml --out out/paper
scene:
  mesh: ../meshes/paper/surface.obj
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
  duration: 90                         # s (paper)
  dt: 0.1
  k_x: 0.5
  k_phi: 1.0e-5
  max_linear_speed: 0.05
  max_angular_speed: 0.005
  bounds: {min: [0, 0, 2.5], max: [12, 12, 3.5]}
  random_init: {seed: 1, count: 7, model: frustum,
                box: {min: [4, 4, 2.5], max: [8, 8, 3.5]},
                rotation_deg: [180, 0, 0], jitter_deg: 5}
