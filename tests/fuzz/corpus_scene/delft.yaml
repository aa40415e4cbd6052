# The Delft block (3dfier test area, see ../meshes/delft/SOURCE.md): terrain, roads, water and
# LoD1.2 buildings at absolute RD coordinates. Eight wide flash LiDARs on 8 m poles at street
# points, tilted toward the street. Run: flashcov evaluate data/scenes/delft.yaml --out out/delft
scene:
  mesh: ../meshes/delft/testarea.obj
  origin: auto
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
sensors:
  - {model: wide120, position: [84956.60, 447478.60, 7.90], look_at: [84962.60, 447484.60, -0.10]}
  - {model: wide120, position: [84875.73, 447607.86, 8.48], look_at: [84881.73, 447601.86, 0.48]}
  - {model: wide120, position: [84983.51, 447584.61, 8.57], look_at: [84977.51, 447590.61, 0.57]}
  - {model: wide120, position: [84856.71, 447507.45, 7.95], look_at: [84862.71, 447513.45, -0.05]}
  - {model: wide120, position: [85050.08, 447510.60, 8.51], look_at: [85044.08, 447504.60, 0.51]}
  - {model: wide120, position: [84927.95, 447540.63, 8.18], look_at: [84933.95, 447546.63, 0.18]}
  - {model: wide120, position: [84841.37, 447564.16, 8.10], look_at: [84847.37, 447558.16, 0.10]}
  - {model: wide120, position: [84927.53, 447595.42, 8.47], look_at: [84921.53, 447601.42, 0.47]}
output:
  heatmap: {resolution: auto, field: coverage}
