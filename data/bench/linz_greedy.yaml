# Greedy placement on Linz (data/bench/README.md, "Greedy on Linz"): the meshes of linz.yaml,
# a district of 300 m x 300 m around its sensors weighted phi = 1 and the rest of the city 0,
# and 13 x 13 mounting positions 25 m apart, 8 m above the district's ground, x 12 headings.
scene:
  mesh: [../../../shared/data/linz_center_lod2/linz_center_lod2.obj, ../../out/bench/linz_ground.ply]
  origin: auto
  relevance:
    - {box: [[-3000, -3000, 0], [3000, 3000, 1000]], phi: 0}
    - {box: [[-371.5, -37.84, 200], [-71.5, 262.16, 600]], phi: 1}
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
sensors: []
optimize:
  candidate_grid:
    model: wide120
    box: [[-371.5, -37.84, 262.63], [-71.5, 262.16, 262.63]]
    step: [25, 25, 0]
    rotations_deg: [[-143.13, 0, -180], [-143.13, 0, -150], [-143.13, 0, -120], [-143.13, 0, -90], [-143.13, 0, -60], [-143.13, 0, -30], [-143.13, 0, 0], [-143.13, 0, 30], [-143.13, 0, 60], [-143.13, 0, 90], [-143.13, 0, 120], [-143.13, 0, 150]]
  target_covered_fraction: 0.5
  max_sensors: 400
