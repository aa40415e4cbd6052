# Greedy placement over the Delft block (data/scenes/delft.yaml's mesh): a grid of 60
# candidates (20 positions in three orientations), the picks refined by the control law: the
# MPI tests' greedy scene with each rank holding its part.
scene:
  mesh: ../../data/meshes/delft/testarea.obj
  origin: auto
  crs: EPSG:7415               # RD New + NAP height (data/meshes/delft/SOURCE.md)
  max_edge: 4.0                # split big terrain triangles: task points of at most 4 m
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
  decay: 0.01
optimize:
  candidate_grid:
    model: wide120
    box: {min: [84850, 447480, 8], max: [85050, 447600, 8]}
    step: [50, 40, 0]
    rotations_deg: [[180, 0, 0], [235, 0, 0], [235, 0, 90]]
  max_sensors: 6
  refine: true
sensors: []
