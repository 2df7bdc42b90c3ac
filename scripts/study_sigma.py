#!/usr/bin/env python3
"""Whether the refinement's 1-sigma tells the truth (docs/experiments/refine_sigma.md).

synthetic: every drive of each sensor's data (`synth --lidar S`, made here when missing) refined
  from +-T cm / +-R deg (FRAMES frames a trial: all, or single frames), `--deskew off`. Per
  camera axis it tallies the share of axis-trials whose true error lies within 2 sigma, and the
  ratio of the median sigma to the median absolute error, for each sigma that result.json
  reports (the covariance, the jackknife, and the reported one), per sensor and for all the
  sensors pooled.
halves: a real drive's frames A:M and M:B refined alone from the same seeded start; per axis,
  whether the two results agree within 2 combined sigma, sqrt(s1^2 + s2^2).

  scripts/study_sigma.py BIN OUT synthetic [--sensors hdl64] [--drives 5] [--frames 20]
      [--per-drive 1] [--t-cm 25] [--r-deg 2.5] [--sigma jackknife]
      [--translation-floors 0.2,0.15 [--run-floor-px 0.15]]
  scripts/study_sigma.py BIN OUT halves --sequence DIR [--split 0:10:20] [--trials 10]
      [--t-cm 10] [--r-deg 1] [--translation-floor-px X [--run-floor-px 0.15]]

A run's results are kept in OUT and reused, so --translation-floors and --translation-floor-px
compare other floors on the same runs.
"""
import argparse
import json
import math
import os

from studylib import run, synthetic_drives

T_AXES = ['x', 'y', 'z']
R_AXES = ['roll', 'pitch', 'yaw']


def signed_residual(result, truth):
    """E = T_est * T_gt^-1: translation [cm] and Euler angles [deg] (frames.md)."""
    def mul(a, b):
        return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]

    def inv(T):
        R = [[T[j][i] for j in range(3)] for i in range(3)]
        t = [-sum(R[i][k] * T[k][3] for k in range(3)) for i in range(3)]
        return [R[0] + [t[0]], R[1] + [t[1]], R[2] + [t[2]], [0, 0, 0, 1]]

    E = mul(result, inv(truth))
    ry = math.asin(max(-1.0, min(1.0, -E[2][0])))
    rx = math.atan2(E[2][1], E[2][2])
    rz = math.atan2(E[1][0], E[0][0])
    return [100 * E[i][3] for i in range(3)], [math.degrees(a) for a in (rx, ry, rz)]


def sigmas(j, translation_floors=(), run_floor_px=0.15):
    """Each sigma result.json reports, per axis: cm then deg (None where not known).

    For each X of translation_floors also 'translation floor X px': the reported sigma with the
    translation's floor taken at X pixels instead of the run's run_floor_px, from the same run
    (the floor scales with its pixels; the rotation is the reported one)."""
    u = j['uncertainty']
    out = {'reported': (j['sigma_cm'], j['sigma_deg']),
           'covariance': (u['covariance_cm'], u['covariance_deg'])}
    if 'jackknife_cm' in u:
        out['jackknife'] = (u['jackknife_cm'], u['jackknife_deg'])
    for px in translation_floors:
        base = u.get('jackknife_cm', u['covariance_cm'])
        floor = u['floor_cm'] * px / run_floor_px
        t = {a: (None if j['sigma_cm'][a] is None else
                 math.hypot(base[a] if base[a] is not None else u['covariance_cm'][a], floor))
             for a in T_AXES}
        out[f'translation floor {px:g} px'] = (t, j['sigma_deg'])
    return {k: [c[a] for a in T_AXES] + [d[a] for a in R_AXES] for k, (c, d) in out.items()}


def median(v):
    v = sorted(v)
    return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])


def tally(rows, label):
    """rows: (errors[6], {kind: sigma[6]}). Prints coverage and sigma / error per axis group."""
    kinds = sorted({k for _, s in rows for k in s})
    for kind in kinds:
        for name, axes in (('translation', range(3)), ('rotation', range(3, 6))):
            pairs = [(abs(e[i]), s[kind][i]) for e, s in rows for i in axes
                     if kind in s and s[kind][i] is not None]
            if not pairs:
                continue
            within = sum(1 for e, s in pairs if e <= 2 * s) / len(pairs)
            me, ms = median([e for e, _ in pairs]), median([s for _, s in pairs])
            unit = 'cm' if name == 'translation' else 'deg'
            print(f'| {label} | {kind} | {name} | {len(pairs)} | {within:.0%} | '
                  f'{me:.4f} {unit} | {ms:.4f} {unit} | {ms / me if me > 0 else float("inf"):.2f} |',
                  flush=True)


def synthetic(a):
    print('| case | sigma | axes | axis-trials | within 2 sigma | median abs error | '
          'median sigma | sigma / error |')
    print('|---|---|---|---|---|---|---|---|')
    sensors = a.sensors.split(',')
    pooled = []
    for sensor in sensors:
        data = synthetic_drives(a.bin, a.out, sensor, a.drives, 20, a.seed, a.threads)
        rows = []
        for d in range(a.drives):
            seq = os.path.join(data, 'sequences', f'{d:02d}')
            starts = [0] if a.frames >= 20 else [k * (20 // a.per_drive) for k in range(a.per_drive)]
            for f in starts:
                out = os.path.join(a.out, f'{sensor}_{a.frames}_{d}_{f}')
                if not os.path.exists(os.path.join(out, 'result.json')):
                    run([a.bin, 'refine', '--sequence', seq, '--frames', f'{f}:{f + a.frames}',
                         '--perturb-t-cm', a.t_cm, '--perturb-r-deg', a.r_deg,
                         '--seed', str(700 + 100 * d + f), '--deskew', 'off', '--sigma', a.sigma,
                         '--out', out, '--force', '--threads', a.threads])
                j = json.load(open(os.path.join(out, 'result.json')))
                if not j['determined'] or j['kept_start']:
                    continue  # no sigma: the start is kept
                e = j['errors_after']  # |E| per camera axis against the drive's truth
                errors = [e['translation_cm'][k] for k in T_AXES] + \
                         [e['rotation_deg'][k] for k in R_AXES]
                rows.append((errors, sigmas(j, a.translation_floors, a.run_floor_px)))
        tally(rows, f'{sensor}, {a.frames} frame{"s" if a.frames > 1 else ""}')
        pooled += rows
    if len(sensors) > 1:
        tally(pooled, f'all {len(sensors)} sensors, {a.frames} frame{"s" if a.frames > 1 else ""}')


def halves(a):
    first, mid, last = (int(x) for x in a.split.split(':'))
    print('| trial | axis agreement (|a - b| / combined sigma) x y z roll pitch yaw | '
          'axes within 2 | ')
    print('|---|---|---|')
    kind = 'reported' if a.translation_floor_px is None else \
        f'translation floor {a.translation_floor_px:g} px'
    floors = [] if a.translation_floor_px is None else [a.translation_floor_px]
    agree_counts = []
    for trial in range(a.trials):
        res = []
        for lo, hi in ((first, mid), (mid, last)):
            out = os.path.join(a.out, f'half_{trial}_{lo}_{hi}')
            if not os.path.exists(os.path.join(out, 'result.json')):
                run([a.bin, 'refine', '--sequence', a.sequence, '--frames', f'{lo}:{hi}',
                     '--perturb-t-cm', a.t_cm, '--perturb-r-deg', a.r_deg,
                     '--seed', str(500 + trial), '--sigma', a.sigma, '--out', out, '--force',
                     '--threads', a.threads])
            res.append(json.load(open(os.path.join(out, 'result.json'))))
        if not all(j['determined'] and not j['kept_start'] for j in res):
            print(f'| {trial} | a half kept its start | - |')
            continue
        # The difference of the two results in the paper's convention, E = T_a * T_b^-1.
        t, r = signed_residual(res[0]['T_cam_lidar'], res[1]['T_cam_lidar'])
        s0, s1 = (sigmas(j, floors, a.run_floor_px)[kind] for j in res)
        z = [abs(d) / math.hypot(x, y) for d, x, y in zip(t + r, s0, s1)]
        within = sum(1 for v in z if v <= 2.0)
        agree_counts.append(within)
        print(f'| {trial} | {" ".join(f"{v:.2f}" for v in z)} | {within} / 6 |', flush=True)
    ok = sum(1 for c in agree_counts if c >= 5)
    print(f'\ntrials with at least 5 of 6 axes within 2 combined sigma: {ok} / {len(agree_counts)}')


def main():
    p = argparse.ArgumentParser()
    p.add_argument('bin')
    p.add_argument('out')
    p.add_argument('mode', choices=['synthetic', 'halves'])
    p.add_argument('--sensors', default='hdl64')
    p.add_argument('--drives', type=int, default=5)
    p.add_argument('--frames', type=int, default=20)
    p.add_argument('--per-drive', type=int, default=1)
    p.add_argument('--seed', type=int, default=100)
    p.add_argument('--t-cm', default=None)
    p.add_argument('--r-deg', default=None)
    p.add_argument('--sigma', default='jackknife')
    p.add_argument('--sequence')
    p.add_argument('--split', default='0:10:20')
    p.add_argument('--trials', type=int, default=10)
    p.add_argument('--threads', default=str(os.cpu_count()))
    p.add_argument('--translation-floors', default='',
                   help='synthetic: also tally the translation with these floors [px], e.g. 0.2,0.15')
    p.add_argument('--translation-floor-px', type=float, default=None,
                   help='halves: combine with the translation floor at this many pixels')
    p.add_argument('--run-floor-px', type=float, default=0.15,
                   help="the translation floor [px] the runs were made with (the refinement's "
                        "default: UncertaintyOptions::translation_floor_px)")
    a = p.parse_args()
    a.translation_floors = [float(x) for x in a.translation_floors.split(',') if x]
    os.makedirs(a.out, exist_ok=True)
    if a.mode == 'synthetic':
        a.t_cm, a.r_deg = a.t_cm or '25', a.r_deg or '2.5'
        synthetic(a)
    else:
        a.t_cm, a.r_deg = a.t_cm or '10', a.r_deg or '1'
        halves(a)


if __name__ == '__main__':
    main()
