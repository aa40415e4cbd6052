# data/bench/linz.yaml with optimize.step_rule normalized (data/bench/README.md, "Step rules on a city").
# The meshes and sensors are linz.yaml's.
scene:
  mesh: [../../../shared/data/linz_center_lod2/linz_center_lod2.obj, ../../out/bench/linz_ground.ply]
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
  - {model: wide120, position: [-221.5, 112.16, 262.63], look_at: [-215.5, 112.16, 254.63]}
  - {model: wide120, position: [-246.5, 112.16, 262.63], look_at: [-240.5, 112.16, 254.63]}
  - {model: wide120, position: [-221.5, 137.16, 262.63], look_at: [-215.5, 137.16, 254.63]}
  - {model: wide120, position: [-196.5, 112.16, 262.63], look_at: [-202.5, 112.16, 254.63]}
  - {model: wide120, position: [-221.5, 87.16, 262.63], look_at: [-227.5, 87.16, 254.63]}
  - {model: wide120, position: [-196.5, 137.16, 262.63], look_at: [-200.74, 141.4, 254.63]}
  - {model: wide120, position: [-196.5, 87.16, 262.63], look_at: [-202.5, 87.16, 254.63]}
  - {model: wide120, position: [-246.5, 87.16, 262.63], look_at: [-250.74, 82.92, 254.63]}
  - {model: wide120, position: [-246.5, 137.16, 262.63], look_at: [-250.74, 132.92, 254.63]}
  - {model: wide120, position: [-171.5, 112.16, 262.63], look_at: [-167.26, 107.92, 254.63]}
  - {model: wide120, position: [-271.5, 112.16, 262.62], look_at: [-275.74, 116.4, 254.61]}
  - {model: wide120, position: [-221.5, 62.16, 262.63], look_at: [-227.5, 62.16, 254.63]}
  - {model: wide120, position: [-221.5, 162.16, 262.63], look_at: [-221.5, 168.16, 254.63]}
  - {model: wide120, position: [-196.5, 162.16, 262.63], look_at: [-196.5, 168.16, 254.63]}
  - {model: wide120, position: [-171.5, 87.16, 262.63], look_at: [-171.5, 93.16, 254.63]}
  - {model: wide120, position: [-246.5, 62.16, 262.63], look_at: [-246.5, 56.16, 254.63]}
  - {model: wide120, position: [-246.5, 162.16, 262.63], look_at: [-250.74, 166.4, 254.63]}
  - {model: wide120, position: [-271.5, 137.16, 262.6], look_at: [-271.5, 143.16, 254.6]}
  - {model: wide120, position: [-196.5, 62.16, 262.63], look_at: [-192.26, 57.92, 254.63]}
  - {model: wide120, position: [-171.5, 137.16, 262.63], look_at: [-171.5, 131.16, 254.63]}
  - {model: wide120, position: [-271.5, 87.16, 262.63], look_at: [-267.26, 82.92, 254.63]}
  - {model: wide120, position: [-271.5, 62.16, 262.63], look_at: [-267.26, 66.4, 254.63]}
  - {model: wide120, position: [-171.5, 162.16, 262.63], look_at: [-175.74, 166.4, 254.63]}
  - {model: wide120, position: [-271.5, 162.16, 262.6], look_at: [-267.26, 166.4, 254.61]}
  - {model: wide120, position: [-171.5, 62.16, 262.63], look_at: [-171.5, 56.16, 254.63]}
  - {model: wide120, position: [-221.5, 187.16, 262.63], look_at: [-217.26, 191.4, 254.63]}
  - {model: wide120, position: [-221.5, 37.16, 262.63], look_at: [-221.5, 43.16, 254.63]}
  - {model: wide120, position: [-146.5, 112.16, 262.63], look_at: [-142.26, 107.92, 254.63]}
  - {model: wide120, position: [-296.5, 112.16, 262.63], look_at: [-300.74, 107.92, 254.65]}
  - {model: wide120, position: [-296.5, 87.16, 262.63], look_at: [-292.26, 82.92, 254.63]}
  - {model: wide120, position: [-246.5, 187.16, 262.63], look_at: [-246.5, 181.16, 254.63]}
  - {model: wide120, position: [-196.5, 37.16, 262.63], look_at: [-200.74, 32.92, 254.63]}
  - {model: wide120, position: [-146.5, 87.16, 262.63], look_at: [-146.5, 81.16, 254.63]}
  - {model: wide120, position: [-196.5, 187.16, 262.63], look_at: [-200.74, 182.92, 254.63]}
  - {model: wide120, position: [-246.5, 37.16, 262.63], look_at: [-250.74, 41.4, 254.63]}
  - {model: wide120, position: [-296.5, 137.16, 262.6], look_at: [-292.26, 132.92, 254.6]}
  - {model: wide120, position: [-146.5, 137.16, 262.63], look_at: [-150.74, 141.4, 254.63]}
  - {model: wide120, position: [-271.5, 37.16, 262.63], look_at: [-275.74, 32.92, 254.63]}
  - {model: wide120, position: [-171.5, 187.16, 262.63], look_at: [-177.5, 187.16, 254.63]}
  - {model: wide120, position: [-146.5, 62.16, 262.88], look_at: [-142.26, 57.92, 255.8]}
  - {model: wide120, position: [-296.5, 62.16, 262.63], look_at: [-302.5, 62.16, 254.63]}
  - {model: wide120, position: [-271.5, 187.16, 262.97], look_at: [-267.26, 191.4, 255.04]}
  - {model: wide120, position: [-296.5, 162.16, 262.6], look_at: [-300.74, 157.92, 254.6]}
  - {model: wide120, position: [-171.5, 37.16, 262.95], look_at: [-177.5, 37.16, 254.71]}
  - {model: wide120, position: [-146.5, 162.16, 262.64], look_at: [-140.5, 162.16, 254.66]}
  - {model: wide120, position: [-221.5, 212.16, 262.63], look_at: [-221.5, 206.16, 254.63]}
  - {model: wide120, position: [-221.5, 12.16, 262.63], look_at: [-227.5, 12.16, 254.63]}
  - {model: wide120, position: [-321.5, 112.16, 262.72], look_at: [-321.5, 106.16, 254.72]}
  - {model: wide120, position: [-121.5, 112.16, 262.63], look_at: [-121.5, 106.16, 254.63]}
  - {model: wide120, position: [-321.5, 137.16, 262.63], look_at: [-325.74, 141.4, 254.63]}
  - {model: wide120, position: [-196.5, 12.16, 262.87], look_at: [-200.74, 7.92, 254.92]}
  - {model: wide120, position: [-121.5, 87.16, 263.11], look_at: [-125.74, 82.92, 255.05]}
  - {model: wide120, position: [-196.5, 212.16, 262.63], look_at: [-200.74, 216.4, 254.63]}
  - {model: wide120, position: [-246.5, 212.16, 262.63], look_at: [-250.74, 207.92, 254.63]}
  - {model: wide120, position: [-121.5, 137.16, 262.8], look_at: [-117.26, 132.92, 254.86]}
  - {model: wide120, position: [-246.5, 12.16, 262.63], look_at: [-250.74, 16.4, 254.63]}
  - {model: wide120, position: [-321.5, 87.16, 262.67], look_at: [-315.5, 87.16, 254.65]}
  - {model: wide120, position: [-296.5, 37.16, 262.63], look_at: [-292.26, 32.92, 254.63]}
  - {model: wide120, position: [-146.5, 37.16, 265.06], look_at: [-150.74, 32.92, 257.04]}
  - {model: wide120, position: [-296.5, 187.16, 262.6], look_at: [-290.5, 187.16, 254.6]}
  - {model: wide120, position: [-146.5, 187.16, 262.67], look_at: [-142.26, 182.92, 254.68]}
  - {model: wide120, position: [-321.5, 62.16, 262.86], look_at: [-325.74, 66.4, 255.07]}
  - {model: wide120, position: [-271.5, 12.16, 262.63], look_at: [-275.74, 7.92, 254.63]}
  - {model: wide120, position: [-171.5, 12.16, 265.05], look_at: [-175.74, 7.92, 257.06]}
optimize:
  step_rule: normalized
  max_linear_speed: 1
  max_angular_speed: 0.1
