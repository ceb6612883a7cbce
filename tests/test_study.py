"""The study runner: its plan, its report, and one small study end to end."""

import json

from davinci_experiments import study


def test_plan_covers_the_seed_study():
    runs = study.plan(['main', 'pd_step', 'ct_regulation', 'suture'])
    names = [r.name for r in runs]
    assert len(names) == len(set(names)) == 2 + 3 + 3 + 24
    assert {r.group for r in runs} == {'main', 'pd_step', 'ct_regulation', 'suture'}
    assert 'suture_seed_rest_at_corners_tf15_ct' in names
    regulation = next(r for r in runs if r.name == 'ct_regulation_100hz').flags
    assert regulation[regulation.index('--mass-scale') + 1] == '1.1'
    assert regulation[regulation.index('--wn') + 1] == '100'


def _metrics(rms_tip, joints):
    return {'tip_error': {'rms': rms_tip, 'max': 2 * rms_tip},
            'joints': {name: dict(values) for name, values in joints.items()}}


def test_conclusions_set_measurements_beside_the_seed():
    joint = {'rms_position_error': 0.01, 'max_velocity_error': 0.1, 'overshoot_pct': 1.0,
             'steady_state_error': 1e-4}
    metrics = {}
    for w, rms in ((40, 0.03), (50, 0.02), (100, 0.01)):
        m = _metrics(0.0, {n: dict(joint, rms_position_error=rms)
                           for n in ('yaw', 'pitch', 'insertion')})
        metrics[f'pd_step_{w}hz'] = dict(m, group='pd_step')
    for law, vel in (('cubic', 0.5), ('rest_at_corners', 0.05)):
        for tf, tip in ((5, 3e-4), (10, 2e-4)):
            for ctl, scale in (('pd', 1.0), ('ct', 0.01)):
                m = _metrics(tip * scale, {'yaw': dict(joint, max_velocity_error=vel)})
                metrics[f'suture_default_{law}_tf{tf}_{ctl}'] = dict(m, group='suture')
    text = '\n'.join(study.conclusions(metrics))
    assert 'Lowest RMS error here: 100 Hz' in text
    assert 'lower under computed torque in 4 of 4' in text
    assert 'insertion steady-state error 0.0001 m' in text
    assert '0.5 vs 0.05' in text
    assert 'decreases with t_f in 4 of 4 series' in text


def test_small_study_end_to_end(tmp_path, monkeypatch):
    runs = [study.RunPlan('step_a', 'steps', ['--controller', 'pd', '--trajectory', 'step',
                                              '--tf', '0.2']),
            study.RunPlan('step_bad', 'steps', ['--controller', 'pd', '--trajectory', 'step',
                                                '--tf', '0.2', '--step-target', '0', '0',
                                                '0.5'])]
    status = study.run_all(runs, tmp_path, log=lambda *_: None)
    assert status['step_a'][0] and not status['step_bad'][0]   # the study goes on
    metrics = study.analyse(runs, status, tmp_path, log=lambda *_: None)
    assert list(metrics) == ['step_a']
    study.write_report(tmp_path, runs, status, metrics)
    report = (tmp_path / 'report.md').read_text()
    assert '| step_a | steps | ok |' in report
    assert '| step_bad | steps | FAILED' in report
    assert json.loads((tmp_path / 'study.json').read_text())['status']['step_a'][0] is True
