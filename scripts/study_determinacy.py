#!/usr/bin/env python3
"""Never quietly worse, on single frames (docs/experiments/determinacy.md).

For each simulated sensor: DRIVES synthetic drives of FRAMES frames (`synth --lidar S`), every
frame refined alone from +-T cm / +-R deg (seed = 1000 x drive + frame), `--deskew off`.
Counts the trials flagged `determined: false`, and among the others those whose result is worse
than the start (rotation geodesic or translation norm larger), and how often the rotation's
1-sigma covers the error (docs/experiments/refine_held_sigma.md).

  scripts/study_determinacy.py BIN OUT [--sensors vlp16,hdl32,hdl64,os128] [--drives 5]
      [--frames 20] [--t-cm 5] [--r-deg 0.5] [--seed 100]
"""
import argparse
import glob
import json
import os

from studylib import HELD_SIGMA_HEADER, held_sigma_line, run, synthetic_drives


def error(e):
    return e['translation_cm']['l2_mean'], e['rotation_deg']['geodesic_mean']


def main():
    p = argparse.ArgumentParser()
    p.add_argument('bin')
    p.add_argument('out')
    p.add_argument('--sensors', default='vlp16,hdl32,hdl64,os128')
    p.add_argument('--drives', type=int, default=5)
    p.add_argument('--frames', type=int, default=20)
    p.add_argument('--t-cm', default='5')
    p.add_argument('--r-deg', default='0.5')
    p.add_argument('--seed', type=int, default=100)
    p.add_argument('--threads', default=str(os.cpu_count()))
    a = p.parse_args()
    print('| sensor | trials | flagged | worse, of the taken | worse, if all were taken | median rotation error taken [deg] |')
    print('|---|---|---|---|---|---|')
    for sensor in a.sensors.split(','):
        data = synthetic_drives(a.bin, a.out, sensor, a.drives, a.frames, a.seed, a.threads)
        flagged = worse_taken = taken = worse_all = trials = 0
        rot_taken = []
        for d in range(a.drives):
            seq = os.path.join(data, 'sequences', f'{d:02d}')
            for f in range(a.frames):
                out = os.path.join(a.out, f'{sensor}_{d}_{f}')
                run([a.bin, 'refine', '--sequence', seq, '--frames', f'{f}:{f + 1}',
                     '--perturb-t-cm', a.t_cm, '--perturb-r-deg', a.r_deg, '--seed',
                     str(1000 * d + f), '--deskew', 'off', '--out', out, '--force',
                     '--threads', a.threads])
                j = json.load(open(os.path.join(out, 'result.json')))
                before = error(j['errors_before'])
                refined = error(j.get('errors_refined', j['errors_after']))
                after = error(j['errors_after'])
                is_worse = lambda e: e[0] > before[0] + 1e-9 or e[1] > before[1] + 1e-9
                trials += 1
                worse_all += is_worse(refined)
                if not j['determined']:
                    flagged += 1
                    continue
                taken += 1
                worse_taken += is_worse(after)
                rot_taken.append(after[1])
        rot_taken.sort()
        med = rot_taken[len(rot_taken) // 2] if rot_taken else float('nan')
        print(f'| {sensor} | {trials} | {flagged / trials:.0%} | {worse_taken} of {taken} '
              f'({worse_taken / max(taken, 1):.1%}) | {worse_all / trials:.0%} | {med:.3f} |',
              flush=True)
    print()
    print(HELD_SIGMA_HEADER)
    for sensor in a.sensors.split(','):
        runs = glob.glob(os.path.join(a.out, sensor + '_*', 'result.json'))
        print(held_sigma_line(sensor, sorted(runs)))


if __name__ == '__main__':
    main()
