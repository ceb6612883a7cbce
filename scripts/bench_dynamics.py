#!/usr/bin/env python3
"""
Time this project's dynamics against Pinocchio on the same model and state.

For one fixed state (q, qd, qdd, tau) print microseconds per call, best of several timeit
repeats, of inverse dynamics, the mass matrix and forward dynamics, for davinci_dynamics
and for Pinocchio called from Python on the five-joint chain of tests/pinocchio_reference.py
(projected with G: rnea, crba, crba + nonLinearEffects + np.linalg.solve), and the ratios.
Both sides are checked to agree before timing.  The machine is printed too.

Usage: scripts/bench_dynamics.py [--model default|seed|PATH] [--repeat N] [--min-time S]
"""

import argparse
import os
from pathlib import Path
import platform
import sys
import timeit

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests'))

import pinocchio as pin  # noqa: E402
import pinocchio_reference  # noqa: E402

from davinci_dynamics import dynamics as dyn  # noqa: E402
from davinci_dynamics.model import load_model  # noqa: E402

Q = np.array([0.3, -0.4, 0.15])
QD = np.array([0.8, -0.5, 0.1])
QDD = np.array([1.2, 0.7, -0.4])


def cpu_model():
    """Return the CPU model name from /proc/cpuinfo (or platform's guess)."""
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def best_us(fn, repeat, min_time):
    """Return the best time per call of fn() in microseconds over `repeat` timeit runs."""
    timer = timeit.Timer(fn)
    number = 1
    while timer.timeit(number) < min_time:
        number *= 2
    return min(timer.repeat(repeat=repeat, number=number)) / number * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--model', default='default', help='preset name or YAML path')
    parser.add_argument('--repeat', type=int, default=15, help='timeit repeats (best is kept)')
    parser.add_argument('--min-time', type=float, default=0.05,
                        help='seconds per timeit run (sets the number of calls)')
    args = parser.parse_args(argv)

    model = load_model(args.model)
    pm, G = pinocchio_reference.build(model)
    data = pm.createData()
    Gt = G.T.copy()
    tau = dyn.inverse_dynamics(model, Q, QD, QDD)

    # Pinocchio >= 3 fills the whole of data.M in crba; the upper-triangle copy the tests
    # make is only needed by older versions, so the baseline skips it when it can.
    M5 = pin.crba(pm, data, G @ Q)
    full_m = bool(np.array_equal(M5, M5.T) and np.count_nonzero(np.tril(M5, -1)))

    def symmetric(M5):
        return M5 if full_m else np.triu(M5) + np.triu(M5, 1).T

    def pin_id():
        return Gt @ pin.rnea(pm, data, G @ Q, G @ QD, G @ QDD)

    def pin_mass():
        return Gt @ symmetric(pin.crba(pm, data, G @ Q)) @ G

    def pin_fd():
        qq = G @ Q
        M5 = symmetric(pin.crba(pm, data, qq))
        n = Gt @ pin.nonLinearEffects(pm, data, qq, G @ QD)
        return np.linalg.solve(Gt @ M5 @ G, tau - n)

    cases = [
        ('inverse dynamics', lambda: dyn.inverse_dynamics(model, Q, QD, QDD), pin_id),
        ('mass matrix', lambda: dyn.mass_matrix(model, Q), pin_mass),
        ('forward dynamics', lambda: dyn.forward_dynamics(model, Q, QD, tau), pin_fd),
    ]
    for name, ours, theirs in cases:   # the two sides compute the same thing
        a, b = ours(), theirs()
        err = np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))
        if not err < 1e-9:
            raise SystemExit(f'bench_dynamics: {name} disagrees with Pinocchio ({err:.2e})')

    print(f'machine: {cpu_model()}, {os.cpu_count()} cores, {platform.machine()}')
    print(f'python {platform.python_version()}, numpy {np.__version__}, '
          f'pinocchio {pin.__version__}, OPENBLAS_CORETYPE='
          f'{os.environ.get("OPENBLAS_CORETYPE", "<unset>")}')
    print(f'davinci_dynamics from {Path(dyn.__file__).parent}')
    print(f'model {model.name!r}, q = {Q.tolist()}, qd = {QD.tolist()}, qdd = {QDD.tolist()}')
    print(f'pinocchio: G^T rnea(G q, G qd, G qdd); G^T crba G; np.linalg.solve(G^T crba G, '
          f'tau - G^T nonLinearEffects){"" if full_m else " (crba upper triangle mirrored)"}')
    print(f'best of {args.repeat} timeit repeats, microseconds per call')
    print(f'{"":18s}{"davinci":>10s}{"pinocchio":>11s}{"ratio":>8s}')
    for name, ours, theirs in cases:
        t_ours = best_us(ours, args.repeat, args.min_time)
        t_pin = best_us(theirs, args.repeat, args.min_time)
        print(f'{name:18s}{t_ours:10.2f}{t_pin:11.2f}{t_ours / t_pin:8.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
