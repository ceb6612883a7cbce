# Seed preset: the suture of seed §5 exactly as the seed ran it (shared/seed, §5.1).
# Use it with the `seed` model (unbounded insertion, yaw in [-2 pi, 2 pi]); with the
# `default` model it is refused by the pre-flight check (metres, not millimetres).
name: seed
# Stitch spacing along the path's y axis (m) and semicircle radius (m): seed §5.1,
# "L = 2 m and rho = pi m".
L: 2.0
rho: 3.141592653589793
# Placement of the path frame alpha in the base frame (seed eqs. 53-54 and the text
# below eq. 56): p = p_alpha + R_alpha r, R = R_alpha R^alpha.
R_alpha: [[0.0, 0.0, 1.0],
          [1.0, 0.0, 0.0],
          [0.0, 1.0, 0.0]]
p_alpha: [-0.15, 0.0, 0.0]   # m
