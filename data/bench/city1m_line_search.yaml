# data/bench/city1m.yaml with optimize.step_rule line_search (data/bench/README.md, "Step rules on a city").
# The mesh and sensors are city1m.yaml's (data/bench/make.sh makes the mesh).
scene:
  mesh: ../../out/bench/city1m.ply
  origin: auto
models:
  wide120:
    receiver_fov_deg: [120, 30]
    emitter_divergence_deg: [124, 34]
    pixels: [128, 32]
    pulse_width_ns: 5
    nominal_range: 60
application:
  required_resolution: 1.0
  acceptable_view_angle_deg: 70
sensors:
  - {model: wide120, position: [-40, 40, 8], look_at: [-34, 40, 0]}
  - {model: wide120, position: [40, -40, 8], look_at: [46, -40, 0]}
  - {model: wide120, position: [-40, -40, 8], look_at: [-34, -40, 0]}
  - {model: wide120, position: [40, 40, 8], look_at: [46, 40, 0]}
  - {model: wide120, position: [40, 120, 8], look_at: [46, 120, 0]}
  - {model: wide120, position: [-120, -40, 8], look_at: [-120, -46, 0]}
  - {model: wide120, position: [120, 40, 8], look_at: [126, 40, 0]}
optimize:
  step_rule: line_search
  max_linear_speed: 1
  max_angular_speed: 0.1
