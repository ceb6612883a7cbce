"""
Offline closed loop: the same plant, control law and reference as the ROS graph, no ROS.

`simulate` runs exactly the lockstep protocol of docs/interfaces.md in one process: at
each t_k = k * period_ns the controller sees the measured state and the reference sampled
at t = t_k * 1e-9, and the plant integrates [t_k, t_k+1] with that effort held.  The ROS
lockstep graph must reproduce it to the last bit (tests/test_lockstep_offline.py).
"""

from dataclasses import dataclass

from davinci_dynamics.kinematics import tip_position
import numpy as np


@dataclass
class Run:
    """Arrays of one run; k = 0..N samples (tau has the effort applied from t_k on)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    q_true: np.ndarray
    qd_true: np.ndarray
    tau_command: np.ndarray
    saturation_count: np.ndarray

    def tip(self, model):
        """Return the actual tip positions (N+1, 3) in m (from the true q)."""
        return np.array([tip_position(model, q) for q in self.q_true])


def simulate(plant, controller, reference, duration_s):
    """
    Run the closed loop for duration_s and return a Run.

    plant: davinci_dynamics.plant.Plant at its initial state; controller: an object with
    compute(q, qd, q_d, qd_d, qdd_d) -> tau (3,); reference: an object with
    sample(t) -> (q_d, qd_d, qdd_d).
    """
    period_ns = plant.config.period_ns
    n_steps = int(round(duration_s * 1e9 / period_ns))
    shape = (n_steps + 1, 3)
    out = {name: np.zeros(shape) for name in
           ('q', 'qd', 'tau', 'q_d', 'qd_d', 'qdd_d', 'q_true', 'qd_true', 'tau_command')}
    t = np.zeros(n_steps + 1)
    for k in range(n_steps + 1):
        t_ns = plant.t_ns
        t[k] = t_ns * 1e-9
        q, qd = plant.measure()
        out['q_true'][k], out['qd_true'][k] = plant.state()
        q_d, qd_d, qdd_d = (np.asarray(x, dtype=float) for x in reference.sample(t_ns * 1e-9))
        out['q'][k], out['qd'][k] = q, qd
        out['q_d'][k], out['qd_d'][k], out['qdd_d'][k] = q_d, qd_d, qdd_d
        tau = np.asarray(controller.compute(q, qd, q_d, qd_d, qdd_d), dtype=float)
        out['tau_command'][k] = tau
        if k < n_steps:
            out['tau'][k] = plant.step(tau).tau_applied
    return Run(t=t, saturation_count=plant.saturation_count.copy(), **out)
