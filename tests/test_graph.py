"""The lockstep graph in one process: step settling, gravity error, bad commands, timeout."""

import time

import numpy as np
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState

from davinci_dynamics import dynamics
from davinci_dynamics import ros_interfaces as ri
from davinci_dynamics.model import load_model
from davinci_experiments.closed_loop import simulate
from davinci_experiments.run_config import RunSpec, build_offline, node_parameters
import graph_harness
from graph_harness import run_graph

DOMAIN = 92


def final_state(probe):
    t, q, qd, _ = max(probe.states, key=lambda s: s[0])
    return t, q, qd


def test_pd_settles_step_with_gravity_error_on_q3_and_ct_removes_it():
    target = np.array([0.5, 0.5, 0.5])
    runs = {}
    for ctl in ('pd', 'ct'):
        spec = RunSpec(controller=ctl, trajectory='step', preset='seed', t_f_s=0.6,
                       duration_s=0.6, step_target=list(target), record=False)
        code, probe, counters = run_graph(node_parameters(spec), DOMAIN)
        assert code == 0 and counters['steps'] == 600
        runs[ctl] = final_state(probe)
    model = load_model('seed')
    _, q_pd, qd_pd = runs['pd']
    assert np.max(np.abs(qd_pd)) < 1e-3                # settled
    e_pd = q_pd - target
    assert np.max(np.abs(e_pd)) < 1e-2 * np.max(target)
    # PD has no gravity term: the static error is the one g(q) needs, e = -K_p^-1 g(q)
    from davinci_control.controllers import PdController, parse_config
    pd = PdController(model, parse_config({'model': 'seed'}))
    e_expected = -dynamics.gravity_torques(model, q_pd) / pd.kp
    assert abs(e_pd[2]) > 1e-5                          # q3 never reaches its reference
    assert e_pd[2] == pytest.approx(e_expected[2], rel=1e-3)
    _, q_ct, qd_ct = runs['ct']
    assert np.max(np.abs(q_ct - target)) < 1e-9        # computed torque removes it
    assert np.max(np.abs(qd_ct)) < 1e-6


def test_ct_tracks_default_suture():
    spec = RunSpec(controller='ct', trajectory='suture', t_f_s=3.0, duration_s=3.0,
                   time_law='rest_at_corners', record=False)
    params = node_parameters(spec)
    code, probe, _ = run_graph(params, DOMAIN)
    assert code == 0
    model = load_model('default')
    refs = {t: q_d for t, q_d, _, _ in probe.references}
    from davinci_dynamics.kinematics import tip_position
    errors = [np.linalg.norm(tip_position(model, q) - tip_position(model, refs[t]))
              for t, q, _, _ in probe.states]
    assert len(errors) == 3001
    assert max(errors) < 1e-5          # 10 micrometres (measured: ~1e-6 m at t_f = 3 s)


class BadController(Node):
    """Answer each state with a valid PD command; at k = 5 send every kind of bad one first."""

    def __init__(self, law, names, **kwargs):
        super().__init__('pd_controller_node', **kwargs)
        self.law, self.names = law, list(names)
        self.stop_after_k = None
        self.pub = self.create_publisher(JointState, ri.EFFORT_COMMAND, ri.STREAM_QOS)
        self.create_subscription(JointState, ri.JOINT_STATES, self._state, ri.STREAM_QOS)
        self.create_subscription(ri.JointTrajectory, ri.REFERENCE, self._ref, ri.STREAM_QOS)
        self.refs, self.states = {}, {}

    def _ref(self, msg):
        t, q_d, qd_d, qdd_d = ri.reference_from_msg(msg)
        self.refs[t] = (q_d, qd_d, qdd_d)
        self._try(t)

    def _state(self, msg):
        t = ri.stamp_to_ns(msg.header.stamp)
        self.states[t] = (np.array(msg.position), np.array(msg.velocity))
        self._try(t)

    def _try(self, t):
        if t not in self.refs or t not in self.states:
            return
        k = t // 1_000_000
        if self.stop_after_k is not None and k > self.stop_after_k:
            return
        tau = self.law.compute(*self.states.pop(t), *self.refs.pop(t))
        if k == 5:
            n = self.names
            bad = [(n, [np.nan, 0.0, 0.0], t), (n, [np.inf, 0.0, 0.0], t),
                   (n, [0.0, 0.0], t), (['a', 'b', 'c'], tau, t), (n[::-1], tau, t),
                   (n, tau, t - 3_000_000), (n, tau, t + 1_000_000), (n, [1e10, 0.0, 0.0], t)]
            for names, effort, stamp in bad:
                self.pub.publish(ri.joint_state_msg(stamp, names, effort=effort))
        self.pub.publish(ri.effort_command_msg(t, self.names, tau))


def _run_with(node_factory, spec, domain, timeout_s=60.0, plant_overrides=None):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from davinci_dynamics.plant_node import PlantNode
    from davinci_trajectory.trajectory_node import TrajectoryNode
    graph_harness.isolate_ros(domain)
    params = node_parameters(spec)
    params['plant_node'].update(plant_overrides or {})
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = []
    try:
        plant = PlantNode(context=ctx, parameter_overrides=graph_harness.to_parameters(
            params['plant_node']))
        traj = TrajectoryNode(context=ctx, parameter_overrides=graph_harness.to_parameters(
            params['trajectory_node']))
        ctl = node_factory(ctx, params)
        nodes = [plant, traj, ctl]
        ex = EventsExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        start = time.monotonic()
        while not plant.done and time.monotonic() - start < timeout_s:
            ex.spin_once(timeout_sec=0.05)
        elapsed = time.monotonic() - start
        ex.shutdown()
        return plant, elapsed, params
    finally:
        for n in nodes:
            n.destroy_node()
        ctx.shutdown()


def _pd_law(params):
    from davinci_control.controllers import PdController, parse_config
    cfg = parse_config(params['pd_controller_node'])
    return PdController(load_model(cfg.model), cfg)


def test_bad_commands_never_reach_the_integrator():
    spec = RunSpec(controller='pd', trajectory='step', t_f_s=0.02, duration_s=0.02,
                   record=False)

    def factory(ctx, params):
        return BadController(_pd_law(params), load_model('default').joint_names, context=ctx)

    plant, _, params = _run_with(factory, spec, domain=93)
    assert plant.exit_code == 0
    assert plant.rejected == {'not_finite': 2, 'wrong_length': 1, 'joint_names': 2,
                              'stale_stamp': 1, 'future_stamp': 1, 'beyond_sanity_bound': 1}
    assert np.all(np.isfinite(plant.plant.q))
    # the bad commands changed nothing: the run equals the clean offline closed loop
    offline = simulate(*build_offline(params))
    assert np.array_equal(plant.plant.q, offline.q_true[-1])


def test_lockstep_timeout_brakes_and_exits_3():
    spec = RunSpec(controller='pd', trajectory='step', t_f_s=1.0, duration_s=1.0,
                   record=False)

    def factory(ctx, params):
        node = BadController(_pd_law(params), load_model('default').joint_names, context=ctx)
        node.stop_after_k = 50       # the controller dies after t = 0.05 s
        return node

    plant, elapsed, _ = _run_with(factory, spec, domain=94, plant_overrides={'lockstep_timeout_s': 0.5})
    assert plant.exit_code == 3
    assert plant.plant.k == 51
    assert plant.plant.braked and np.all(plant.plant.qd == 0.0)
    assert 'brakes engaged' in plant.status[1]
    assert elapsed < 10.0
