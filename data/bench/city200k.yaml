# A benchmark city: flashcov gencity --triangles 200000 --seed 2 --sensor-count 7
# Regenerate with data/bench/make.sh; bench with flashcov bench THIS_FILE.
scene:
  mesh: ../../out/bench/city200k.ply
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
  - {model: wide120, position: [-40, -40, 8], look_at: [-40, -46, 0]}
  - {model: wide120, position: [40, -40, 8], look_at: [40, -46, 0]}
  - {model: wide120, position: [-40, 40, 8], look_at: [-46, 40, 0]}
  - {model: wide120, position: [40, 40, 8], look_at: [40, 46, 0]}
  - {model: wide120, position: [-120, 40, 8], look_at: [-126, 40, 0]}
  - {model: wide120, position: [120, -40, 8], look_at: [120, -34, 0]}
  - {model: wide120, position: [-120, -40, 8], look_at: [-126, -40, 0]}
