# Parameters of plant_node (units in the names or in plant_node.PARAMETERS).
plant_node:
  ros__parameters:
    model: default
    mode: lockstep
    control_period_s: 0.001
    substeps: 2
    duration_s: 10.0
    q0: [0.0, 0.0, 0.12]
    qd0: [0.0, 0.0, 0.0]
    friction_viscous: [0.0, 0.0, 0.0]
    torque_noise_power: [0.0, 0.0, 0.0]
    torque_noise_seed: 1
    measurement_noise_std: [0.0, 0.0, 0.0]
    measurement_noise_std_qd: [0.0, 0.0, 0.0]
    measurement_seed: 2
    hard_stops: true
    saturate: true
    effort_sanity_bound: 1000000000.0
    lockstep_timeout_s: 2.0
    startup_timeout_s: 60.0
    startup_retry_s: 0.5
    settle_s: 0.3
    min_command_publishers: 1
    min_state_subscribers: 1
    min_clock_subscribers: 1
    command_timeout_s: 0.05
    diagnostics_period_steps: 100
