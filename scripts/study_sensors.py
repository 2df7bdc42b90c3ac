#!/usr/bin/env python3
"""Accuracy of the refinement on each simulated LiDAR (docs/experiments/lidar_sensors.md).

For each sensor: DRIVES synthetic drives of 20 frames (`synth --lidar S --seed SEED`, made here
when missing), each refined with all its frames from +-T cm / +-R deg (seed 700 + 100 x drive),
`--deskew off`. Prints a row per drive, then per sensor the paper's Mean (the mean over drives
of the mean of the three per-axis errors), the share of drives within 2 cm / 0.1 deg (L2 /
geodesic) and the mean time.

  scripts/study_sensors.py BIN OUT [--sensors vlp16,hdl32,hdl64,os128] [--drives 20]
      [--seed 100] [--t-cm 25] [--r-deg 2.5]
"""
import argparse
import json
import os

from studylib import run, synthetic_drives

NAMES = {'vlp16': 'VLP-16', 'hdl32': 'HDL-32E', 'hdl64': 'HDL-64E', 'os128': 'OS1-128'}


def refine_drive(a, sensor, data, d):
    out = os.path.join(a.out, f'{sensor}_{d:02d}')
    if not os.path.exists(os.path.join(out, 'result.json')):
        run([a.bin, 'refine', '--sequence', os.path.join(data, 'sequences', f'{d:02d}'),
             '--perturb-t-cm', a.t_cm, '--perturb-r-deg', a.r_deg, '--seed', str(700 + 100 * d),
             '--deskew', 'off', '--out', out, '--force', '--threads', a.threads])
    return json.load(open(os.path.join(out, 'result.json')))


def main():
    p = argparse.ArgumentParser()
    p.add_argument('bin')
    p.add_argument('out')
    p.add_argument('--sensors', default='vlp16,hdl32,hdl64,os128')
    p.add_argument('--drives', type=int, default=20)
    p.add_argument('--seed', type=int, default=100)
    p.add_argument('--t-cm', default='25')
    p.add_argument('--r-deg', default='2.5')
    p.add_argument('--threads', default=str(os.cpu_count()))
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    summary = []
    print('| sensor | drive | start (L2 / geodesic) | result (L2 / geodesic) | Mean (cm / deg) | '
          'determined | time [s] |')
    print('|---|---|---|---|---|---|---|')
    for sensor in a.sensors.split(','):
        data = synthetic_drives(a.bin, a.out, sensor, a.drives, 20, a.seed, a.threads)
        rows = []
        for d in range(a.drives):
            j = refine_drive(a, sensor, data, d)
            b, e = j['errors_before'], j['errors_after']
            rows.append((e['translation_cm']['mean'], e['rotation_deg']['mean'],
                         e['translation_cm']['l2_mean'], e['rotation_deg']['geodesic_mean'],
                         j['timings_s']['total']))
            print(f'| {NAMES[sensor]} | {d:02d} | {b["translation_cm"]["l2_mean"]:.1f} cm / '
                  f'{b["rotation_deg"]["geodesic_mean"]:.2f} deg | {rows[-1][2]:.2f} cm / '
                  f'{rows[-1][3]:.3f} deg | {rows[-1][0]:.2f} / {rows[-1][1]:.3f} | '
                  f'{j["determined"]} | {rows[-1][4]:.1f} |', flush=True)
        n = len(rows)
        summary.append((NAMES[sensor], n, sum(r[0] for r in rows) / n, sum(r[1] for r in rows) / n,
                        sum(1 for r in rows if r[2] <= 2.0 and r[3] <= 0.1) / n,
                        sum(r[4] for r in rows) / n))
    print('\n| sensor | drives | Mean (cm / deg) | within 2 cm / 0.1 deg | time [s] |')
    print('|---|---|---|---|---|')
    for name, n, mt, mr, success, seconds in summary:
        print(f'| {name} | {n} | {mt:.2f} / {mr:.3f} | {success:.0%} | {seconds:.1f} |')


if __name__ == '__main__':
    main()
