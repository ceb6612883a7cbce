"""Real-time mode: wall-timer stepping, latest command held, command timeout -> brakes."""

import numpy as np

from davinci_experiments.run_config import RunSpec, node_parameters
from graph_harness import run_graph

DOMAIN = 90


def test_realtime_without_controller_brakes_and_finishes():
    params = node_parameters(RunSpec(controller='pd', trajectory='step', mode='realtime',
                                     t_f_s=0.2, duration_s=0.2, record=False))
    plant_only = {'plant_node': dict(params['plant_node'], min_command_publishers=0,
                                     min_state_subscribers=0, min_clock_subscribers=0,
                                     command_timeout_s=0.02)}
    code, _, counters = run_graph(plant_only, DOMAIN, probe=False)
    assert code == 0
    assert counters['steps'] == 200
    assert counters['answers'] == 0
    assert counters['brake_events'] == 1      # no command: brakes engaged after the timeout


def test_realtime_graph_runs_with_latest_command():
    params = node_parameters(RunSpec(controller='ct', trajectory='step', mode='realtime',
                                     t_f_s=0.3, duration_s=0.3, record=False,
                                     q0=[0.1, 0.1, 0.12], step_target=[0.1, 0.1, 0.12]))
    params['plant_node']['command_timeout_s'] = 0.2
    code, probe, counters = run_graph(params, DOMAIN)
    assert code == 0
    assert counters['steps'] == 300
    assert counters['answers'] > 0
    assert sum(counters['rejected'].values()) == 0
    _, q, qd, _ = max(probe.states, key=lambda s: s[0])
    assert np.all(np.isfinite(q)) and np.max(np.abs(q - [0.1, 0.1, 0.12])) < 1e-2
