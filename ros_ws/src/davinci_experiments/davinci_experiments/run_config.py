"""
One run's configuration: from a few study-level choices to every node's parameters.

`scripts/run_sim.sh` calls `python -m davinci_experiments.run_config ... --out DIR`, which
writes DIR/params/<node>.yaml (keyed `<node_name>: ros__parameters:`) and DIR/run.json.
The offline closed loop builds its objects from the same parameter dictionaries with the
same parsing functions the nodes use (`build_offline`), so both see identical settings.
"""

import argparse
from dataclasses import asdict, dataclass, field
import json
import math
from pathlib import Path
import sys

from davinci_control.controllers import ComputedTorqueController, parse_config, PdController
from davinci_dynamics.model import load_model
from davinci_dynamics.plant import Plant
from davinci_dynamics.plant_node import PARAMETERS as PLANT_PARAMETERS
from davinci_dynamics.plant_node import PlantConfig
from davinci_trajectory.reference import build_reference
from davinci_trajectory.trajectory_node import PARAMETERS as TRAJECTORY_PARAMETERS
from davinci_trajectory.trajectory_node import reference_config_from_parameters
import yaml

CONTROLLER_NODES = {'pd': 'pd_controller_node', 'ct': 'computed_torque_node'}
VERSION = '0.1.0'


@dataclass
class RunSpec:
    """The study-level choices of one run (units in the names)."""

    name: str = 'run'
    controller: str = 'ct'                  # pd | ct
    trajectory: str = 'suture'              # suture | step
    preset: str = 'default'                 # model and path preset: default | seed
    time_law: str = 'cubic'                 # cubic | rest_at_corners
    t_f_s: float = 10.0
    natural_frequency_hz: float = 50.0
    damping_ratio: float = 1.0
    mode: str = 'lockstep'
    duration_s: float = None                # default: t_f + settle_s (suture), t_f (step)
    settle_s: float = 0.5
    control_period_s: float = 0.001
    substeps: int = 2
    mass_scale: float = 1.0
    torque_noise_power: float = 0.0
    torque_noise_seed: int = 1
    q0: list = None                         # default: q_d(0) (suture), zeros (step)
    step_target: list = None                # default: (1, 1, 1) seed, inside limits default
    b_max: list = None
    record: bool = True
    storage: str = 'mcap'
    extra: dict = field(default_factory=dict)

    def validate(self):
        """Raise ValueError naming the first bad choice."""
        choices = {'controller': ('pd', 'ct'), 'trajectory': ('suture', 'step'),
                   'preset': ('default', 'seed'), 'time_law': ('cubic', 'rest_at_corners'),
                   'mode': ('lockstep', 'realtime'), 'storage': ('mcap', 'sqlite3')}
        for key, allowed in choices.items():
            if getattr(self, key) not in allowed:
                raise ValueError(f'{key} must be one of {", ".join(allowed)}, '
                                 f'got {getattr(self, key)!r}')
        for key in ('t_f_s', 'natural_frequency_hz', 'damping_ratio', 'control_period_s',
                    'mass_scale'):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{key} must be a positive number, got {value!r}')


def default_step_target(preset):
    """Return the step target: the seed's unit step, or a step inside the default limits."""
    return [1.0, 1.0, 1.0] if preset == 'seed' else [0.5, 0.5, 0.15]


def node_parameters(spec):
    """Return {node_name: parameters} for every node of the run described by spec."""
    spec.validate()
    step_target = spec.step_target or default_step_target(spec.preset)
    trajectory = {name: default for name, (default, _, _) in TRAJECTORY_PARAMETERS.items()}
    trajectory.update(model=spec.preset, kind=spec.trajectory, path_preset=spec.preset,
                      time_law=spec.time_law, t_f_s=float(spec.t_f_s),
                      step_target=[float(x) for x in step_target])
    model = load_model(spec.preset)
    if spec.q0 is not None:
        q0 = [float(x) for x in spec.q0]
    elif spec.trajectory == 'suture':
        config, _ = reference_config_from_parameters(trajectory)
        q0 = [float(x) for x in build_reference(model, config).sample(0.0)[0]]
    else:
        q0 = [0.0, 0.0, 0.0]
    duration = spec.duration_s if spec.duration_s is not None else (
        spec.t_f_s + (spec.settle_s if spec.trajectory == 'suture' else 0.0))
    plant = {name: default for name, (default, _) in PLANT_PARAMETERS.items()}
    plant.update(model=spec.preset, mode=spec.mode, control_period_s=spec.control_period_s,
                 substeps=int(spec.substeps), duration_s=float(duration), q0=q0,
                 torque_noise_power=[float(spec.torque_noise_power)] * 3,
                 torque_noise_seed=int(spec.torque_noise_seed),
                 min_state_subscribers=2 if spec.record else 1,
                 min_clock_subscribers=2 if spec.record else 1)
    controller = {'model': spec.preset, 'natural_frequency_hz': [spec.natural_frequency_hz] * 3,
                  'damping_ratio': [spec.damping_ratio] * 3,
                  'control_period_s': spec.control_period_s, 'mode': spec.mode}
    if spec.controller == 'ct':
        controller['mass_scale'] = float(spec.mass_scale)
    elif spec.b_max:
        controller['b_max'] = [float(x) for x in spec.b_max]
    params = {'plant_node': plant, CONTROLLER_NODES[spec.controller]: controller,
              'trajectory_node': trajectory}
    for node, extra in spec.extra.items():
        params.setdefault(node, {}).update(extra)
    return params


def run_metadata(spec, params):
    """Return the run description stored in run.json and in the bag's custom metadata."""
    return {'run_name': spec.name, 'project_version': VERSION, 'spec': asdict(spec),
            'parameters': params}


def write_run(spec, out_dir):
    """Write out_dir/params/<node>.yaml and out_dir/run.json; return the parameters."""
    out = Path(out_dir)
    (out / 'params').mkdir(parents=True, exist_ok=True)
    params = node_parameters(spec)
    for node, values in params.items():
        with open(out / 'params' / f'{node}.yaml', 'w') as f:
            yaml.safe_dump({node: {'ros__parameters': values}}, f, sort_keys=True)
    meta = run_metadata(spec, params)
    (out / 'run.json').write_text(json.dumps(meta, indent=2, sort_keys=True))
    if spec.record:
        recorder = {'output_dir': str(out / 'bag'), 'storage': spec.storage,
                    'metadata_json': json.dumps(meta, sort_keys=True)}
        with open(out / 'params' / 'recorder_node.yaml', 'w') as f:
            yaml.safe_dump({'recorder_node': {'ros__parameters': recorder}}, f)
    return params


def build_offline(params):
    """Return (plant, controller, reference, duration_s) built as the nodes build them."""
    plant_p = dict(params['plant_node'])
    model = load_model(plant_p['model'])
    plant = Plant(model, PlantConfig(
        control_period_s=float(plant_p['control_period_s']), substeps=int(plant_p['substeps']),
        q0=tuple(plant_p['q0']), qd0=tuple(plant_p['qd0']),
        friction_viscous=tuple(plant_p['friction_viscous']),
        torque_noise_power=tuple(plant_p['torque_noise_power']),
        torque_noise_seed=int(plant_p['torque_noise_seed']),
        measurement_noise_std=tuple(plant_p['measurement_noise_std']),
        measurement_noise_std_qd=tuple(plant_p['measurement_noise_std_qd']),
        measurement_seed=int(plant_p['measurement_seed']),
        hard_stops=bool(plant_p['hard_stops']), saturate=bool(plant_p['saturate'])))
    if 'computed_torque_node' in params:
        cfg = parse_config(params['computed_torque_node'])
        controller = ComputedTorqueController(load_model(cfg.model), cfg)
    else:
        cfg = parse_config(params['pd_controller_node'])
        controller = PdController(load_model(cfg.model), cfg)
    ref_config, _ = reference_config_from_parameters(params['trajectory_node'])
    reference = build_reference(load_model(params['trajectory_node']['model']), ref_config)
    return plant, controller, reference, float(plant_p['duration_s'])


def parse_args(argv):
    """Parse the run_sim.sh flags into a RunSpec and an output directory."""
    ap = argparse.ArgumentParser(prog='run_config', description=__doc__)
    ap.add_argument('--out', required=True)
    ap.add_argument('--name', default=None)
    ap.add_argument('--controller', default='ct')
    ap.add_argument('--trajectory', default='suture')
    ap.add_argument('--preset', default='default')
    ap.add_argument('--time-law', default='cubic')
    ap.add_argument('--tf', type=float, default=10.0)
    ap.add_argument('--wn', type=float, default=50.0)
    ap.add_argument('--zeta', type=float, default=1.0)
    ap.add_argument('--mode', default='lockstep')
    ap.add_argument('--duration', type=float, default=None)
    ap.add_argument('--period', type=float, default=0.001)
    ap.add_argument('--substeps', type=int, default=2)
    ap.add_argument('--mass-scale', type=float, default=1.0)
    ap.add_argument('--torque-noise', type=float, default=0.0)
    ap.add_argument('--noise-seed', type=int, default=1)
    ap.add_argument('--q0', type=float, nargs=3, default=None)
    ap.add_argument('--step-target', type=float, nargs=3, default=None)
    ap.add_argument('--storage', default='mcap')
    ap.add_argument('--no-record', action='store_true')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override one node parameter (VALUE is YAML), repeatable')
    a = ap.parse_args(argv)
    extra = {}
    for item in a.set:
        key, sep, value = item.partition('=')
        node, dot, name = key.partition('.')
        if not (sep and dot and node and name):
            raise SystemExit(f'run_config: --set takes NODE.PARAM=VALUE, got {item!r}')
        extra.setdefault(node, {})[name] = yaml.safe_load(value)
    spec = RunSpec(name=a.name or Path(a.out).name, controller=a.controller,
                   trajectory=a.trajectory, preset=a.preset, time_law=a.time_law, t_f_s=a.tf,
                   natural_frequency_hz=a.wn, damping_ratio=a.zeta, mode=a.mode,
                   duration_s=a.duration, control_period_s=a.period, substeps=a.substeps,
                   mass_scale=a.mass_scale, torque_noise_power=a.torque_noise,
                   torque_noise_seed=a.noise_seed, q0=a.q0, step_target=a.step_target,
                   record=not a.no_record, storage=a.storage, extra=extra)
    return spec, a.out


def main(argv=None):
    """Write the run's parameter files; print the controller node's name."""
    spec, out = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        write_run(spec, out)
    except ValueError as err:
        print(f'run_config: {err}', file=sys.stderr)
        return 2
    print(CONTROLLER_NODES[spec.controller])
    return 0


if __name__ == '__main__':
    sys.exit(main())
