# Parameters of trajectory_node (davinci_trajectory); read once at start-up.
# Start: trajectory_node --ros-args --params-file <share>/davinci_trajectory/config/trajectory.yaml
trajectory_node:
  ros__parameters:
    model: default              # model preset ('default' | 'seed') or a YAML model file
    kind: suture                # 'suture' (seed §5) or 'step' (seed §3.1 / §4.1)
    path_preset: default        # 'default' (surgical, inside the default limits) or 'seed'
    path_file: ''               # YAML path file (L, rho, R_alpha, p_alpha); overrides the preset
    time_law: cubic             # 'cubic' (seed eq. 59) or 'rest_at_corners'
    t_f_s: 10.0                 # s, duration of the path (seed §5.1.1)
    # Step reference target (rad, rad, m). The seed's unit step (1, 1, 1) needs model 'seed';
    # the seed's §4.1 test is step_target [0, 0, 0] with the plant starting from an offset
    # (with model 'seed' and min_insertion_m 0: q3 = 0 is the remote centre).
    step_target: [0.5, 0.5, 0.12]
    min_insertion_m: 0.02       # m, pre-flight: least distance of the tip to the RCM
    min_cos_pitch: 0.1          # pre-flight: least |cos pitch| (yaw-axis singularity)
    path_samples: 400           # poses in reference_path
    preflight_samples: 4001     # pre-flight samples in s and in t
