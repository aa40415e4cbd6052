# A benchmark city: flashcov gencity --triangles 10000000 --seed 1 --sensor-count 64
# Regenerate with data/bench/make.sh; bench with flashcov bench THIS_FILE.
scene:
  mesh: ../../out/bench/city10m.ply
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
  - {model: wide120, position: [-120, 40, 8], look_at: [-114, 40, 0]}
  - {model: wide120, position: [40, -120, 8], look_at: [40, -126, 0]}
  - {model: wide120, position: [-120, -40, 8], look_at: [-114, -40, 0]}
  - {model: wide120, position: [40, 120, 8], look_at: [40, 126, 0]}
  - {model: wide120, position: [-40, 120, 8], look_at: [-40, 126, 0]}
  - {model: wide120, position: [-40, -120, 8], look_at: [-40, -126, 0]}
  - {model: wide120, position: [120, 40, 8], look_at: [120, 34, 0]}
  - {model: wide120, position: [120, -40, 8], look_at: [126, -40, 0]}
  - {model: wide120, position: [-120, 120, 8], look_at: [-126, 120, 0]}
  - {model: wide120, position: [120, -120, 8], look_at: [114, -120, 0]}
  - {model: wide120, position: [-120, -120, 8], look_at: [-126, -120, 0]}
  - {model: wide120, position: [120, 120, 8], look_at: [114, 120, 0]}
  - {model: wide120, position: [-200, -40, 8], look_at: [-200, -46, 0]}
  - {model: wide120, position: [200, -40, 8], look_at: [194, -40, 0]}
  - {model: wide120, position: [-200, 40, 8], look_at: [-200, 34, 0]}
  - {model: wide120, position: [40, -200, 8], look_at: [34, -200, 0]}
  - {model: wide120, position: [-40, -200, 8], look_at: [-40, -206, 0]}
  - {model: wide120, position: [200, 40, 8], look_at: [200, 46, 0]}
  - {model: wide120, position: [40, 200, 8], look_at: [40, 194, 0]}
  - {model: wide120, position: [-40, 200, 8], look_at: [-40, 206, 0]}
  - {model: wide120, position: [200, 120, 8], look_at: [194, 120, 0]}
  - {model: wide120, position: [120, -200, 8], look_at: [120, -194, 0]}
  - {model: wide120, position: [120, 200, 8], look_at: [114, 200, 0]}
  - {model: wide120, position: [-200, 120, 8], look_at: [-200, 114, 0]}
  - {model: wide120, position: [200, -120, 8], look_at: [200, -114, 0]}
  - {model: wide120, position: [-120, 200, 8], look_at: [-120, 194, 0]}
  - {model: wide120, position: [-200, -120, 8], look_at: [-206, -120, 0]}
  - {model: wide120, position: [-120, -200, 8], look_at: [-120, -194, 0]}
  - {model: wide120, position: [40, -280, 8], look_at: [34, -280, 0]}
  - {model: wide120, position: [200, -200, 8], look_at: [200, -194, 0]}
  - {model: wide120, position: [200, 200, 8], look_at: [200, 194, 0]}
  - {model: wide120, position: [-40, 280, 8], look_at: [-40, 274, 0]}
  - {model: wide120, position: [280, -40, 8], look_at: [280, -46, 0]}
  - {model: wide120, position: [40, 280, 8], look_at: [40, 286, 0]}
  - {model: wide120, position: [-280, -40, 8], look_at: [-274, -40, 0]}
  - {model: wide120, position: [280, 40, 8], look_at: [280, 34, 0]}
  - {model: wide120, position: [-40, -280, 8], look_at: [-34, -280, 0]}
  - {model: wide120, position: [-200, -200, 8], look_at: [-200, -194, 0]}
  - {model: wide120, position: [-200, 200, 8], look_at: [-200, 206, 0]}
  - {model: wide120, position: [-280, 40, 8], look_at: [-274, 40, 0]}
  - {model: wide120, position: [-280, -120, 8], look_at: [-274, -120, 0]}
  - {model: wide120, position: [-120, -280, 8], look_at: [-126, -280, 0]}
  - {model: wide120, position: [-120, 280, 8], look_at: [-114, 280, 0]}
  - {model: wide120, position: [-280, 120, 8], look_at: [-286, 120, 0]}
  - {model: wide120, position: [280, -120, 8], look_at: [274, -120, 0]}
  - {model: wide120, position: [280, 120, 8], look_at: [280, 114, 0]}
  - {model: wide120, position: [120, 280, 8], look_at: [120, 286, 0]}
  - {model: wide120, position: [120, -280, 8], look_at: [120, -274, 0]}
  - {model: wide120, position: [280, -200, 8], look_at: [280, -206, 0]}
  - {model: wide120, position: [200, 280, 8], look_at: [200, 286, 0]}
  - {model: wide120, position: [-200, -280, 8], look_at: [-200, -286, 0]}
  - {model: wide120, position: [-200, 280, 8], look_at: [-200, 274, 0]}
  - {model: wide120, position: [280, 200, 8], look_at: [286, 200, 0]}
  - {model: wide120, position: [-280, -200, 8], look_at: [-280, -206, 0]}
  - {model: wide120, position: [-280, 200, 8], look_at: [-280, 206, 0]}
  - {model: wide120, position: [200, -280, 8], look_at: [206, -280, 0]}
  - {model: wide120, position: [360, 40, 8], look_at: [360, 34, 0]}
  - {model: wide120, position: [360, -40, 8], look_at: [360, -46, 0]}
  - {model: wide120, position: [-360, 40, 8], look_at: [-360, 46, 0]}
  - {model: wide120, position: [40, 360, 8], look_at: [40, 366, 0]}
