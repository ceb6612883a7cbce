"""davinci-model: print the model, B(q) at home and B_max beside the seed's values."""

import argparse
import sys

import numpy as np

from .dynamics import gravity_torques, mass_matrix, worst_case_inertia
from .model import load_model, ModelError

SEED_B_MAX = np.array([21.93, 0.68, 3.0])
SEED_REASONS = (
    'The seed never states e, b, sigma, gamma (they came from an earlier assignment); this '
    'model derives them from its own COM table (e = 0.30 m, b = 0.25 m, b sin(gamma) = '
    "0.10 m, sigma = pi), so every lever arm of B_11 and B_22 differs from the seed's.",
    "The seed's link-1 inertia has a minus sign on its first entry (not physical); this "
    'model uses the positive value.',
    "Link 5's COM is 0.5 m behind the tip (seed Table 1): at the seed's q3 = 0.5 m it sits "
    'on the remote centre of motion, so link 5 adds only its own rotational inertia to '
    'B_11 and B_22; B_33 = m5 = 3 kg is geometry-free and matches exactly.',
)


def report(model, q3_nominal=None):
    """Return the text report for one model: summary, B at home, B_max vs the seed."""
    q_home = np.array([0.0, 0.0, q3_nominal if q3_nominal is not None else
                       float(np.clip(model.q3_nominal, model.q_min[2], model.q_max[2]))])
    with np.printoptions(precision=6, suppress=True):
        lines = [model.summary(), '', f'home q = {q_home.tolist()}',
                 f'B(q_home) =\n{mass_matrix(model, q_home)}',
                 f'g(q_home) = {gravity_torques(model, q_home)}']
    wc = worst_case_inertia(model, q3_nominal=q3_nominal)
    where = ('insertion fixed at %g m' % wc.q3_nominal if wc.q3_nominal is not None
             else 'over the joint-limit box')
    lines += ['', f'worst-case inertia B_max ({where}):']
    lines += ['  ' + line for line in wc.describe(model.joint_names)]
    lines += ['', f'{"joint":<10} {"this model":>12} {"seed":>8} {"ratio":>8}']
    for i, name in enumerate(model.joint_names):
        lines.append(f'{name:<10} {wc.b_max[i]:>12.4f} {SEED_B_MAX[i]:>8.2f} '
                     f'{wc.b_max[i] / SEED_B_MAX[i]:>8.3f}')
    lines += ['', "why the values differ from the seed's (21.93, 0.68, 3):"]
    lines += [f'  - {r}' for r in SEED_REASONS]
    return '\n'.join(lines)


def main(argv=None):
    """Print the report; exit 2 with the loader's message on a bad model file."""
    parser = argparse.ArgumentParser(prog='davinci-model', description=__doc__)
    parser.add_argument('--model', action='append',
                        help='preset (default, seed) or YAML path; repeatable '
                             '(default: both presets)')
    parser.add_argument('--q3-nominal', type=float, default=None,
                        help='fix insertion at this value for B_max (the seed used 0.5 m)')
    args = parser.parse_args(argv)
    sources = args.model or ['seed', 'default']
    for i, source in enumerate(sources):
        try:
            model = load_model(source)
        except ModelError as err:
            print(f'davinci-model: {err}', file=sys.stderr)
            return 2
        if i:
            print('\n' + '=' * 72 + '\n')
        print(report(model, args.q3_nominal))
    return 0


if __name__ == '__main__':
    sys.exit(main())
