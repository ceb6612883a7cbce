"""
Run the seed's study through the ROS graph, record every run, analyse, write report.md.

Groups (seed §3.1, §4.1, §5.1): `pd_step` (PD unit step at 40, 50, 100 Hz, zeta = 1, seed
preset), `ct_regulation` (computed torque to q_d = 0 from an offset start, mass mismatch
and torque noise, 40, 50, 100 Hz), `suture` (t_f = 5, 10, 15 s, PD vs computed torque,
both time laws, both presets) and `main` (the default suture, PD and computed torque:
the README's first command). Each run is one `scripts/run_sim.sh` call; a failed run is
reported and the study goes on.
"""

import argparse
from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import subprocess
import sys
import time

# The checkout (scripts/run_sim.sh lives there): set by the scripts, else found from here.
ROOT = Path(os.environ.get('DAVINCI_ROOT', Path(__file__).resolve().parents[4]))


@dataclass
class RunPlan:
    """One run: its name, group and run_sim.sh flags."""

    name: str
    group: str
    flags: list = field(default_factory=list)


def plan(groups, t_f_values=(5.0, 10.0, 15.0)):
    """Return the RunPlans of the requested groups."""
    runs = []
    if 'main' in groups:
        for ctl in ('pd', 'ct'):
            runs.append(RunPlan(f'main_{ctl}', 'main', ['--controller', ctl, '--tf', '10']))
    if 'pd_step' in groups:
        for wn in (40, 50, 100):
            runs.append(RunPlan(f'pd_step_{wn}hz', 'pd_step', [
                '--controller', 'pd', '--trajectory', 'step', '--preset', 'seed', '--wn',
                str(wn), '--tf', '1.0', '--q0', '0', '0', '0', '--step-target', '1', '1', '1']))
    if 'ct_regulation' in groups:
        for wn in (40, 50, 100):
            runs.append(RunPlan(f'ct_regulation_{wn}hz', 'ct_regulation', [
                '--controller', 'ct', '--trajectory', 'step', '--preset', 'seed', '--wn',
                str(wn), '--tf', '1.0', '--q0', '0.5', '0.5', '0.5', '--step-target', '0', '0',
                '0', '--mass-scale', '1.1', '--torque-noise', '0.1',
                '--set', 'trajectory_node.min_insertion_m=0.0']))
    if 'suture' in groups:
        for preset in ('default', 'seed'):
            for law in ('cubic', 'rest_at_corners'):
                for t_f in t_f_values:
                    for ctl in ('pd', 'ct'):
                        runs.append(RunPlan(
                            f'suture_{preset}_{law}_tf{t_f:g}_{ctl}', 'suture',
                            ['--controller', ctl, '--preset', preset, '--time-law', law,
                             '--tf', f'{t_f:g}']))
    return runs


def run_all(runs, out, log=print):
    """Run every plan with run_sim.sh; return {name: (ok, seconds, message)}."""
    status = {}
    for i, run in enumerate(runs, 1):
        target = out / 'runs' / run.name
        log(f'[{i}/{len(runs)}] {run.name}: running ...')
        start = time.monotonic()
        proc = subprocess.run([str(ROOT / 'scripts' / 'run_sim.sh'), *run.flags, '--out',
                               str(target), '--domain-id', str(150 + i % 50)],
                              capture_output=True, text=True)
        seconds = time.monotonic() - start
        ok = proc.returncode == 0 and (target / 'bag' / 'metadata.yaml').exists()
        message = 'ok' if ok else (proc.stderr.strip().splitlines() or ['failed'])[-1]
        status[run.name] = (ok, seconds, message)
        log(f'[{i}/{len(runs)}] {run.name}: {"ok" if ok else "FAILED: " + message} '
            f'({seconds:.1f} s)')
    return status


def analyse(runs, status, out, log=print):
    """Analyse each group's successful bags together; return {run name: metrics}."""
    from davinci_experiments.analyze_cli import analyze
    metrics = {}
    for group in dict.fromkeys(r.group for r in runs):
        bags = [out / 'runs' / r.name / 'bag' for r in runs
                if r.group == group and status[r.name][0]]
        if not bags:
            continue
        log(f'analysing {group}: {len(bags)} bag(s)')
        for res in analyze(bags, out / 'analysis' / group):
            metrics[Path(res['bag']).parent.name] = dict(res, group=group)
    return metrics


def _worst(m, key):
    return max(j[key] for j in m['joints'].values() if j[key] is not None)


def _joint(m, joint, key):
    return m['joints'][joint][key]


def conclusions(metrics):
    """Return Markdown lines setting each seed conclusion beside what this study measured."""
    lines = ["## The seed's conclusions beside this study", '']

    def have(*names):
        return all(n in metrics for n in names)

    steps = [f'pd_step_{w}hz' for w in (40, 50, 100)]
    if have(*steps):
        rms = {w: _worst(metrics[f'pd_step_{w}hz'], 'rms_position_error') for w in (40, 50, 100)}
        over = {w: max((j['overshoot_pct'] or 0.0) for j in
                       metrics[f'pd_step_{w}hz']['joints'].values()) for w in (40, 50, 100)}
        best = min(rms, key=rms.get)
        lines += ['* **Best ω_n (seed: 50 Hz for both controllers).** PD unit step, worst-joint '
                  'RMS error: ' + ', '.join(f'{w} Hz {rms[w]:.4g}' for w in rms)
                  + '; largest overshoot: ' + ', '.join(f'{w} Hz {over[w]:.3g} %' for w in over)
                  + f'. Lowest RMS error here: {best} Hz. These runs are lockstep: the '
                  'controller answers within the period, and the discrete loop at 100 Hz keeps '
                  'a phase margin of 39.6° (controller start-up report); with one period of '
                  "delay, as in real time, it has none. The seed does not describe its loop's "
                  'sampling or delay, so whether that explains its preference for 50 Hz cannot '
                  'be checked from the seed.']
    sut = {k: m for k, m in metrics.items() if m['group'] in ('suture', 'main')
           and m.get('tip_error')}
    pairs = [(k, k[:-2] + 'ct') for k in sut if k.endswith('_pd') and k[:-2] + 'ct' in sut]
    if pairs:
        wins = sum(sut[c]['tip_error']['rms'] < sut[p]['tip_error']['rms'] for p, c in pairs)
        lines += [f'* **Computed torque beats PD (seed: yes, but with error spikes on q1).** '
                  f'Tip RMS error lower under computed torque in {wins} of {len(pairs)} '
                  'PD/CT pairs: ' + '; '.join(
                      f'{p[:-3]}: PD {sut[p]["tip_error"]["rms"]:.3g} m, CT '
                      f'{sut[c]["tip_error"]["rms"]:.3g} m' for p, c in pairs[:6])
                  + ('; ...' if len(pairs) > 6 else '') + '.']
    if have('pd_step_50hz'):
        e3 = _joint(metrics['pd_step_50hz'], 'insertion', 'steady_state_error')
        ct = [m for k, m in metrics.items() if k.startswith('ct_regulation')]
        ct_e3 = [_joint(m, 'insertion', 'steady_state_error') for m in ct]
        lines += [f'* **q3 never reaches its reference under PD (seed: yes).** PD step at '
                  f'50 Hz: insertion steady-state error {e3:.3g} m, the static deflection '
                  'K_p⁻¹ g(q) that gravity causes (PD has no gravity term; '
                  'tests/test_graph.py checks it equals K_p⁻¹ g to 0.1 %). Computed torque '
                  'cancels g: ' + (', '.join(f'{x:.3g} m' for x in ct_e3 if x is not None)
                                   or 'see ct_regulation') + ' with a 10 % mass mismatch and '
                  'torque noise. The seed blamed the unbounded trocar axis; the cause is '
                  'gravity.']
    spikes = []
    for k, m in sut.items():
        if '_cubic_' in k:
            other = k.replace('_cubic_', '_rest_at_corners_')
            if other in sut:
                spikes.append((k, _worst(m, 'max_velocity_error'),
                               _worst(sut[other], 'max_velocity_error')))
    if spikes:
        lines += ['* **Velocity spikes at the sub-path transitions (seed: yes).** A single '
                  'cubic over the whole path keeps ṡ > 0 through the tangent corners, so ṗ_d '
                  'jumps there and q̇_d with it. Worst-joint max velocity error, single cubic '
                  'vs rest at corners: ' + '; '.join(
                      f'{k}: {a:.3g} vs {b:.3g}' for k, a, b in spikes[:6])
                  + ('; ...' if len(spikes) > 6 else '') + '.']
    by_tf = {}
    for k, m in sut.items():
        if '_tf' in k:
            base, tf_ctl = k.split('_tf')
            tf, ctl = tf_ctl.split('_')
            by_tf.setdefault((base, ctl), {})[float(tf)] = m['tip_error']['rms']
    mono = [(key, v) for key, v in by_tf.items() if len(v) > 1]
    if mono:
        better = sum(all(v[a] >= v[b] for a, b in zip(sorted(v), sorted(v)[1:]))
                     for _, v in mono)
        lines += [f'* **Slower t_f tracks better (seed: yes).** Tip RMS error decreases with '
                  f't_f in {better} of {len(mono)} series: ' + '; '.join(
                      f'{b} {c}: ' + ', '.join(f't_f {t:g} s {v[t]:.3g} m' for t in sorted(v))
                      for (b, c), v in mono[:4]) + ('; ...' if len(mono) > 4 else '') + '.']
    lines += ['', "Differences from the seed's numbers also come from the model: the seed never "
              'gave e, b, σ, γ, so this model derives them from its COM table (README, '
              '"Worst-case inertia against the seed"), and its B_max differs.']
    return lines


def write_report(out, runs, status, metrics):
    """Write out/report.md: run status, per-group tables, figures, conclusions."""
    lines = ['# da Vinci Xi simulation study', '',
             'Every run went through the ROS graph (`scripts/run_sim.sh`, one process per '
             'node, lockstep, recorded to a bag) and was analysed from its bag '
             '(`davinci-analyze`).', '', '## Runs', '',
             '| run | group | status | wall time (s) |', '|---|---|---|---|']
    for r in runs:
        ok, seconds, message = status[r.name]
        lines.append(f'| {r.name} | {r.group} | {"ok" if ok else "FAILED: " + message} | '
                     f'{seconds:.1f} |')
    for group in dict.fromkeys(r.group for r in runs):
        directory = out / 'analysis' / group
        if not (directory / 'metrics.md').exists():
            continue
        table = '\n'.join('##' + line if line.startswith('#') else line
                          for line in (directory / 'metrics.md').read_text().splitlines())
        lines += ['', f'## {group}', '', table]
        for png in sorted(directory.glob('compare_*.png')):
            lines.append(f'![{png.stem}]({png.relative_to(out)})')
        if not any(directory.glob('compare_*.png')):
            for png in sorted(directory.glob('*/*.png')):
                lines.append(f'![{png.stem}]({png.relative_to(out)})')
    lines += [''] + conclusions(metrics)
    (out / 'report.md').write_text('\n'.join(lines) + '\n')
    (out / 'study.json').write_text(json.dumps(
        {'status': {k: list(v) for k, v in status.items()}, 'metrics': metrics}, indent=2,
        default=str))


def main(argv=None):
    """Run the chosen groups; exit 1 if any run failed (the report is written anyway)."""
    ap = argparse.ArgumentParser(prog='study', description=__doc__.splitlines()[0])
    ap.add_argument('--out', required=True)
    ap.add_argument('--groups', default='pd_step,ct_regulation,suture',
                    help='comma list of main, pd_step, ct_regulation, suture')
    ap.add_argument('--tf', default='5,10,15', help='suture t_f values, s')
    args = ap.parse_args(argv)
    groups = [g for g in args.groups.split(',') if g]
    unknown = set(groups) - {'main', 'pd_step', 'ct_regulation', 'suture'}
    if unknown:
        print(f'study: unknown group(s) {", ".join(sorted(unknown))}', file=sys.stderr)
        return 2
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    runs = plan(groups, tuple(float(x) for x in args.tf.split(',')))
    start = time.monotonic()
    status = run_all(runs, out)
    metrics = analyse(runs, status, out)
    write_report(out, runs, status, metrics)
    failed = [n for n, (ok, _, _) in status.items() if not ok]
    print(f'study: {len(runs) - len(failed)}/{len(runs)} runs ok in '
          f'{time.monotonic() - start:.0f} s; report: {out / "report.md"}')
    if failed:
        print(f'study: failed runs: {", ".join(failed)}', file=sys.stderr)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
