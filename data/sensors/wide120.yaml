# A generic wide flash LiDAR used by the benchmark and city scenes (issue #6): not a product.
# Paste under `models:` of a scene.
wide120:
  receiver_fov_deg: [120, 30]       # 120° x 30° receiver field of view
  emitter_divergence_deg: [124, 34] # the beam slightly wider than the receiver
  pixels: [128, 32]
  pulse_width_ns: 5                 # R_c = 0.749 m
  nominal_range: 60                 # with required_resolution 1 m: z_max = z_h = 36.95 m
