# A flat district of Linz (AT): 300 m x 300 m of LoD2 buildings cropped from the city centre
# (building bases within about 1-2 m of each other, see ../meshes/linz/SOURCE.md) on a ground plane
# at the lowest base height. Ten wide flash LiDARs on 6 m poles at open street points, tilted
# 35 degrees from vertical along the street. Run: flashcov evaluate data/scenes/linz_district.yaml --out out/linz
scene:
  mesh: [../meshes/linz/district.obj, ../meshes/linz/ground.obj]
  max_edge: 4.0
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
  - {model: wide120, position: [884, -946, 265.088], look_at: [888.20, -946.00, 259.088]}
  - {model: wide120, position: [848, -802, 265.088], look_at: [851.40, -799.53, 259.088]}
  - {model: wide120, position: [716, -802, 265.088], look_at: [717.30, -798.01, 259.088]}
  - {model: wide120, position: [692, -910, 265.088], look_at: [690.70, -906.01, 259.088]}
  - {model: wide120, position: [776, -730, 265.088], look_at: [772.60, -727.53, 259.088]}
  - {model: wide120, position: [872, -730, 265.088], look_at: [867.80, -730.00, 259.088]}
  - {model: wide120, position: [788, -922, 265.088], look_at: [784.60, -924.47, 259.088]}
  - {model: wide120, position: [788, -850, 265.088], look_at: [786.70, -853.99, 259.088]}
  - {model: wide120, position: [716, -970, 265.088], look_at: [717.30, -973.99, 259.088]}
  - {model: wide120, position: [848, -874, 265.088], look_at: [851.40, -876.47, 259.088]}
