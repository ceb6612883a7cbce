# Default preset: the seed's suture shape sized for surgery and placed inside the
# `default` model's joint limits (yaw +-1.59 rad, pitch +-0.93 rad, insertion 0-0.24 m).
#
# How it was chosen:
# * rho = 8 mm: the needle arc pi rho = 25 mm is a common 26 mm half-circle suture
#   needle; the bite is 2 rho = 16 mm wide.
# * L = 10 mm: stitch spacing of a running suture (5-10 mm).
#   Total length L + 3 pi rho + 2 sqrt(L^2 + 4 rho^2) = 0.1231 m, 12.3 mm/s on average
#   over the default t_f = 10 s (peak 18.5 mm/s with the cubic law).
# * R_alpha as in the seed: alpha-z (the needle depth) runs along base x, which is the
#   instrument axis at q = 0 (tip = q3 (-cos q1 cos q2, -sin q1 cos q2, sin q2)), so the
#   bites go deeper along the insertion; the wound line (alpha-y) runs along base z.
# * p_alpha centres the path on the instrument axis at 14 cm: base x in
#   [-0.140, -0.132] m, y in [-8, 8] mm, z in [-15, 15] mm.  Hence, over the whole path,
#   insertion 0.132-0.141 m (0.13 m from the remote-centre singularity, 0.10 m below the
#   upper limit), |yaw| <= 0.061 rad and |pitch| <= 0.113 rad (cos pitch >= 0.99):
#   far from every joint limit and from both singularities (checked by the pre-flight).
name: default
L: 0.01            # m
rho: 0.008         # m
R_alpha: [[0.0, 0.0, 1.0],
          [1.0, 0.0, 0.0],
          [0.0, 1.0, 0.0]]
p_alpha: [-0.14, -0.008, -0.015]   # m
