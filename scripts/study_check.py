#!/usr/bin/env python3
"""Drift detection of `calibformer check` (docs/experiments/check.md).

Moves the calibration of a drive by exactly T cm and R deg, each in a random direction
(T_moved = dT * T_cam_lidar, dT in the camera frame), runs `check --init` on the moved pose and
tallies the verdicts per move.

  scripts/study_check.py BIN SEQUENCE OUT --moves 0:0,1:0.1,2:0.2,5:0.5,10:1 --trials 20 \
      [--calib FILE] [-- extra check flags, e.g. --deskew off]
"""
import argparse
import json
import math
import os
import random
import subprocess
import sys


def rotation(axis, angle):
    x, y, z = axis
    c, s, C = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]


def unit(rng):
    while True:
        v = [rng.gauss(0, 1) for _ in range(3)]
        n = math.sqrt(sum(a * a for a in v))
        if n > 1e-9:
            return [a / n for a in v]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def moved(T, t_cm, r_deg, rng):
    R = rotation(unit(rng), math.radians(r_deg))
    t = [a * t_cm / 100.0 for a in unit(rng)]
    dT = [R[0] + [t[0]], R[1] + [t[1]], R[2] + [t[2]], [0.0, 0.0, 0.0, 1.0]]
    return matmul(dT, T)


def main():
    p = argparse.ArgumentParser()
    p.add_argument('bin')
    p.add_argument('sequence')
    p.add_argument('out')
    p.add_argument('--moves', default='0:0,1:0.1,2:0.2,5:0.5,10:1')
    p.add_argument('--trials', type=int, default=20)
    p.add_argument('--calib', default=None)
    p.add_argument('--threads', default=str(os.cpu_count()))
    args, extra = p.parse_known_args()
    extra = [e for e in extra if e != '--']
    calib = args.calib or os.path.join(args.sequence, 'calib.txt')
    os.makedirs(args.out, exist_ok=True)
    T = None  # the calibration's T_cam_lidar as calibformer reads it (the first, unmoved check)
    rows = []
    for move in args.moves.split(','):
        t_cm, r_deg = (float(x) for x in move.split(':'))
        counts = {'ok': 0, 'drifted': 0, 'undetermined': 0}
        seconds = []
        for trial in range(args.trials):
            rng = random.Random(1000 * trial + int(10 * t_cm) + int(1000 * r_deg))
            out = os.path.join(args.out, f'check_{t_cm}_{r_deg}_{trial}')
            cmd = [args.bin, 'check', '--sequence', args.sequence, '--calib', calib,
                   '--out', out, '--force', '--threads', args.threads] + extra
            if T is None:
                if t_cm != 0 or r_deg != 0:
                    sys.exit('the first move must be 0:0 (it reads the calibration)')
            else:
                init = os.path.join(args.out, f'init_{t_cm}_{r_deg}_{trial}.json')
                json.dump({'T_cam_lidar': moved(T, t_cm, r_deg, rng)}, open(init, 'w'))
                cmd += ['--init', init]
            rc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
            if rc not in (0, 3, 4):
                sys.exit(f'{" ".join(cmd)}: exit {rc}')
            j = json.load(open(os.path.join(out, 'check.json')))
            if T is None:
                T = json.load(open(os.path.join(out, 'refine', 'result.json')))['start']['T_cam_lidar']
            counts[j['verdict']] += 1
            seconds.append(j['seconds'])
            if trial > 0 and t_cm == 0 and r_deg == 0:
                break  # a move of 0 is the same run every trial
        n = sum(counts.values())
        rows.append((t_cm, r_deg, n, counts, sum(seconds) / len(seconds)))
        print(f'| {t_cm:g} cm / {r_deg:g} deg | {n} | {counts["drifted"] / n:.0%} | '
              f'{counts["ok"] / n:.0%} | {counts["undetermined"] / n:.0%} | {rows[-1][4]:.1f} |',
              flush=True)


if __name__ == '__main__':
    main()
