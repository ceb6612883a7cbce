"""The ROS lockstep graph reproduces the offline closed loop, in one process."""

import numpy as np
import pytest

from davinci_experiments.closed_loop import simulate
from davinci_experiments.run_config import RunSpec, build_offline, node_parameters
from graph_harness import run_graph

DOMAIN = 91


@pytest.mark.parametrize('controller, trajectory, extra', [
    ('ct', 'suture', dict(t_f_s=0.6, duration_s=0.6, mass_scale=1.1)),
    ('pd', 'step', dict(t_f_s=0.3, duration_s=0.3, natural_frequency_hz=40.0)),
])
def test_lockstep_graph_equals_offline(controller, trajectory, extra):
    spec = RunSpec(controller=controller, trajectory=trajectory, record=False,
                   torque_noise_power=1e-6, **extra)
    params = node_parameters(spec)
    code, probe, counters = run_graph(params, DOMAIN)
    assert code == 0
    assert sum(counters['rejected'].values()) == 0
    offline = simulate(*build_offline(params))
    n = len(offline.t)
    states = {t: (q, qd, eff) for t, q, qd, eff in probe.states}
    assert sorted(states) == [round(t * 1e9) for t in offline.t]   # every state exactly once
    q = np.array([states[k][0] for k in sorted(states)])
    qd = np.array([states[k][1] for k in sorted(states)])
    assert q.shape == (n, 3)
    assert np.max(np.abs(q - offline.q)) <= 1e-12
    assert np.max(np.abs(qd - offline.qd)) <= 1e-12
    commands = {t: tau for t, tau in probe.commands}
    tau = np.array([commands[k] for k in sorted(states)[:-1]])
    assert np.max(np.abs(tau - offline.tau_command[:-1])) <= 1e-12
    # in fact bit for bit: the graph and the offline loop run the same float operations
    assert np.array_equal(q, offline.q)
