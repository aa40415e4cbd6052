scene: {mesh: m.obj}
models:
  m: {receiver_fov_deg: [60, 40], pixels: [4, 2], pulse_width_ns: 10, nominal_range: 8, emitter_divergence_deg: [50, 30], emitter_baseline: [0.1, 0, 0], center: [0, 0, 4]}
application: {acceptable_view_angle_deg: 60, occlusion: {emitter: true}}
sensors: [{model: m, position: [0, 0, 5], look_at: [1, 1, 0], roll_deg: 10, fixed: [x, eta], bounds: {min: [0,0,0], max: [1,1,6]}}]
optimize: {stop: {window: 5}, candidate_grid: {model: m, box: {min: [0,0,5], max: [2,2,5]}, step: [1,1,0], rotations_deg: [[180,0,0]]}}
output: {heatmap: {resolution: 0.5, field: reason}}
