"""
Analyse recorded runs: ``davinci-analyze BAG [BAG...] --out DIR``.

Writes ``DIR/metrics.json``, ``DIR/metrics.md`` and, per run, ``DIR/<run>/*.png``
(joint errors, velocity errors, efforts, 3-D tip path); with several bags also the
overlays ``DIR/compare_*.png`` and a comparison table.  Exit codes: 0 success, 2 a bag
missing, unreadable, empty or without the needed topics (the message names it).
"""

import argparse
import json
from pathlib import Path
import re
import sys

from davinci_experiments.bag_io import BagReadError, read_run
from davinci_experiments.metrics import run_metrics

EXIT_OK = 0
EXIT_BAD_INPUT = 2


def _fmt(value, digits=4):
    if value is None:
        return '–'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, int):
        return str(value)
    return f'{value:.{digits}g}'


def _safe_name(name):
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name).strip('._') or 'run'


JOINT_COLUMNS = (
    ('rms_position_error', 'RMS e'), ('max_position_error', 'max abs e'),
    ('rms_velocity_error', 'RMS ė'), ('max_velocity_error', 'max abs ė'),
    ('overshoot_pct', 'overshoot %'), ('settling_time_s', 't_s 2 % [s]'),
    ('steady_state_error', 'e_ss'), ('peak_effort', 'peak effort'),
    ('rms_effort', 'RMS effort'))


def markdown(results):
    """Return the Markdown report (per-run tables, then a comparison table)."""
    lines = ['# Run metrics', '',
             'Errors are desired − actual (rad, rad/s; insertion m, m/s); efforts N·m / N. '
             '"–": not defined (not a step-like joint, or not settled).', '']
    for res in results:
        lines += [f'## {res["name"]}', '', f'bag: `{res["bag"]}`, {res["samples"]} samples, '
                  f'{res["duration_s"]:.4g} s', '']
        lines.append('| joint | ' + ' | '.join(h for _, h in JOINT_COLUMNS) + ' |')
        lines.append('|---' * (len(JOINT_COLUMNS) + 1) + '|')
        for joint, m in res['joints'].items():
            lines.append(f'| {joint} | ' + ' | '.join(_fmt(m[k]) for k, _ in JOINT_COLUMNS)
                         + ' |')
        sat = res['saturation']
        tip = res['tip_error']
        lines += ['', f'- saturation count: {_fmt(sat["total"])} (source: {sat["source"]})',
                  '- tip error: ' + (f'RMS {_fmt(tip["rms"])} m, max {_fmt(tip["max"])} m'
                                     if tip else 'no tip_pose/reference_pose'), '']
    if len(results) > 1:
        joints = list(results[0]['joints'])
        lines += ['## Comparison', '']
        head = ['run'] + [f'RMS e {j}' for j in joints] + [f'max abs e {j}' for j in joints] \
            + ['tip RMS [m]', 'tip max [m]', 'saturation']
        lines.append('| ' + ' | '.join(head) + ' |')
        lines.append('|---' * len(head) + '|')
        for res in results:
            row = [res['name']]
            row += [_fmt(res['joints'].get(j, {}).get('rms_position_error')) for j in joints]
            row += [_fmt(res['joints'].get(j, {}).get('max_position_error')) for j in joints]
            tip = res['tip_error'] or {}
            row += [_fmt(tip.get('rms')), _fmt(tip.get('max')),
                    _fmt(res['saturation']['total'])]
            lines.append('| ' + ' | '.join(row) + ' |')
        lines.append('')
    return '\n'.join(lines)


def analyze(bags, out, namespace=None, figures=True):
    """
    Read, measure and plot ``bags`` into directory ``out``; return the results list.

    Raises BagReadError naming the first bad bag (nothing is written then).
    """
    runs = [read_run(bag, namespace=namespace) for bag in bags]
    seen = {}
    for run in runs:  # unique run names
        base = run.name
        seen[base] = seen.get(base, 0) + 1
        if seen[base] > 1:
            run.name = f'{base}_{seen[base]}'
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = [run_metrics(run) for run in runs]
    if figures:
        from davinci_experiments import plots
        for run, res in zip(runs, results):
            directory = out / _safe_name(run.name)
            directory.mkdir(exist_ok=True)
            res['figures'] = [str(p.relative_to(out)) for p in plots.all_figures([run], directory)]
        compare = [str(p.relative_to(out)) for p in plots.all_figures(runs, out, 'compare_')] \
            if len(runs) > 1 else []
    else:
        compare = []
    report = {'runs': results, 'comparison_figures': compare}
    (out / 'metrics.json').write_text(json.dumps(report, indent=2) + '\n', encoding='utf8')
    (out / 'metrics.md').write_text(markdown(results), encoding='utf8')
    return results


def main(argv=None):
    """Run the command line; return the exit code."""
    parser = argparse.ArgumentParser(
        prog='davinci-analyze',
        description='Compute tracking metrics and figures of recorded runs (rosbag2 bags).')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='bag directory (one per run)')
    parser.add_argument('--out', required=True, metavar='DIR', help='output directory')
    parser.add_argument('--namespace', default=None,
                        help='arm namespace to analyse when a bag holds several')
    parser.add_argument('--no-figures', action='store_true', help='write metrics only')
    args = parser.parse_args(argv)
    try:
        results = analyze(args.bags, args.out, args.namespace, figures=not args.no_figures)
    except BagReadError as err:
        print(f'davinci-analyze: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    for res in results:
        worst = max((m['rms_position_error'] or 0.0) for m in res['joints'].values())
        print(f'{res["name"]}: {res["samples"]} samples, worst joint RMS error {worst:.4g}')
    print(f'wrote {Path(args.out) / "metrics.json"} and metrics.md')
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
