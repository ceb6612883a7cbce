# Seed preset: the seed's own limits (none on insertion). da Vinci Xi patient-side manipulator, reduced to three actuated joints
# (q1 outer yaw, q2 outer pitch, q3 insertion). SI units throughout.
# Source: the seed dynamics report (shared/seed/000_8b5724b44780e5fd.txt, Table 1 and
# Table 4) and shared/design.md §3; every number says where it came from.
name: seed
joint_names: [yaw, pitch, insertion]

geometry:
  # Link 3 COM sits mid-link at -0.15 on x3 (seed Table 1)  =>  e = 2 * 0.15.
  e: 0.30
  # Link 2 COM sits mid-link at -0.125 on x2 (seed Table 1)  =>  b = 2 * 0.125.
  b: 0.25
  # Link 4 COM at -0.05 on x4 and a4 = b sin(gamma) = 2 * 0.05  =>  gamma = asin(0.1 / b).
  gamma: 0.41151684606748806   # asin(0.4) rad
  # sigma: the seed never gives it. Link 1's COM in seed Table 1 is (0, -0.2, 0) in frame 1;
  # in the DH table the vector from frame 1 to the joint-1 axis is (-e sin(sigma), e cos(sigma), 0)
  # in frame 1, which lies on -y1 only for sin(sigma) = 0, cos(sigma) < 0  =>  sigma = pi.
  # The tool tip and the remote centre of motion do not depend on sigma (tested).
  sigma: 3.141592653589793

# Inertial parameters, link i in DH frame i: mass (kg), COM (m) and inertia about the COM
# (kg m^2) with axes of frame i. Cylinders r = 0.05 m, h = 0.2 m (seed eq. 2): 
#   Ia = m (3 r^2 + h^2) / 12, Ir = m r^2 / 2; link 5 cuboid w = 0.1, d = 0.2, h = 0.2 (seed eq. 3).
links:
  - name: link1
    mass: 3.0                       # seed Table 1
    com: [0.0, -0.2, 0.0]           # seed Table 1
    # seed Table 1 prints -m(3r^2+h^2)/12 as the first entry: not physical; the positive value.
    inertia: [[0.011875, 0.0, 0.0], [0.0, 0.00375, 0.0], [0.0, 0.0, 0.011875]]
  - name: link2
    mass: 1.5
    com: [-0.125, 0.0, 0.0]
    inertia: [[0.001875, 0.0, 0.0], [0.0, 0.0059375, 0.0], [0.0, 0.0, 0.0059375]]
  - name: link3
    mass: 1.5
    com: [-0.15, 0.0, 0.0]
    inertia: [[0.001875, 0.0, 0.0], [0.0, 0.0059375, 0.0], [0.0, 0.0, 0.0059375]]
  - name: link4
    mass: 1.0
    com: [-0.05, 0.0, -0.05]
    inertia: [[0.0039583333333333335, 0.0, 0.0], [0.0, 0.0039583333333333335, 0.0], [0.0, 0.0, 0.00125]]
  - name: link5
    mass: 3.0
    com: [-0.03, 0.0, -0.5]
    inertia: [[0.02, 0.0, 0.0], [0.0, 0.0125, 0.0], [0.0, 0.0, 0.0125]]

gravity: [0.0, 0.0, -9.81]          # m/s^2, base frame (design §3)

# The seed's workspace: yaw over two turns (its suture crosses yaw = pi), pitch over its branch, insertion unbounded (seed §3),
# no velocity or effort limit (the seed's Simulink model had none).
limits:
  position_min: [-6.283185307179586, -1.5707963267948966, -.inf]
  position_max: [6.283185307179586, 1.5707963267948966, .inf]
  velocity_max: [.inf, .inf, .inf]
  effort_max: [.inf, .inf, .inf]

# Insertion at which B_max is evaluated when insertion is unbounded (seed §3: 0.5 m).
q3_nominal: 0.5
