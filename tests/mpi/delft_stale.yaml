# The Delft block (data/scenes/delft.yaml) optimized with stale visibility between refreshes
# and an early stop (its last row made exact): the MPI tests' scene for them with each rank
# holding its part.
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
  visibility_refresh_steps: 3
  stop: {window: 0.4, rel_tol: 0.5}
sensors:
  - {model: wide120, position: [84956.60, 447478.60, 7.90], look_at: [84956.60, 447466.60, -0.10]}
  - {model: wide120, position: [84875.73, 447607.86, 8.48], look_at: [84871.63, 447619.14, 0.48]}
  - {model: wide120, position: [84983.51, 447584.61, 8.57], look_at: [84976.63, 447574.78, 0.57]}
  - {model: wide120, position: [84856.71, 447507.45, 7.95], look_at: [84866.54, 447514.33, -0.05]}
  - {model: wide120, position: [85050.08, 447510.60, 8.51], look_at: [85056.96, 447500.77, 0.51]}
  - {model: wide120, position: [84927.95, 447540.63, 8.18], look_at: [84939.54, 447543.74, 0.18]}
  - {model: wide120, position: [84841.37, 447564.16, 8.10], look_at: [84832.18, 447556.45, 0.10]}
  - {model: wide120, position: [84927.53, 447595.42, 8.47], look_at: [84929.61, 447607.24, 0.47]}
