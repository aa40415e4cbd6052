# LeddarTech Vu8 flash LiDAR, the variant of the paper's experiments ("VU8-100°x3°").
# Paste under `models:` of a scene. Values and their sources:
vu8:
  receiver_fov_deg: [92, 3]        # paper Table I: azimuth 92° ± 4°, elevation 3° ± 0.6°
  emitter_divergence_deg: [100, 3] # paper Section V-A: the "100° x 3°" beam option
  pixels: [8, 1]                   # paper Table I: 8 channels x 1
  pulse_width_ns: 20               # paper Table I: T_w = 20 ns (R_c = 2.998 m, sensors/README.md)
  nominal_range: 34                # ASSUMPTION: the paper gives no range. 34 m is the
                                   # figure of apps/README.md's example; LeddarTech's Vu8
                                   # documentation lists the range per beam option (the
                                   # wide 100° beam has the shortest); check it for your unit.
