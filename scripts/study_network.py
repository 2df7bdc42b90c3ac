#!/usr/bin/env python3
"""The network on rigs it never trained on (docs/experiments/network_generalist.md).

Each part runs `calibformer` trials and prints a Markdown table against the targets of
docs/models.md. A trial gives one drive (or frame) one deviation, drawn per axis from the range
(`--perturb-t-cm T --perturb-r-deg R --seed TRIAL`).

  scripts/study_network.py BIN OUT PART [--model CKPT] [--trials 20] [--threads N] [--data DIR]

PART:
  kitti360   the network stage alone (--refine off, fused over the 20 frames) from
             +-50 cm / +-5 deg on the KITTI-360 drive: the share of trials inside the
             refinement's basin (25 cm and 2.5 deg on every axis), per-frame errors, time
  objects    the same per single KITTI object frame (000000-000005)
  calibrate  the whole pipeline from +-1 m / +-10 deg on the KITTI-360 drive, against the
             refinement's own optimum (`refine` from +-10 cm / +-1 deg; landing within
             1 cm / 0.05 deg on every axis), and the network taken
  refine     the refinement alone (no network stage: `refine`) from +-1 m / +-10 deg, bounds
             110 cm / 11 deg, the figure beside `calibrate`
  synthetic  the network stage alone from +-50 cm / +-5 deg on held-out randomised drives
             (--data: a `synth --randomise` root, one trial per sequence): mean per axis over the
             frames against the start's
  offset     camera use: `eval` on the KITTI-360 drive from +-50 cm / +-5 deg, each scan with its
             own image and with the image 10 frames later (--image-offset 10), 3 seeds
  synthcal   the whole pipeline from +-1 m / +-10 deg on the held-out randomised drives
             (--deskew off): final mean and success (2 cm and 0.2 deg on every axis... and the
             1 cm / 0.05 deg mean of docs/refine.md)
"""
import argparse
import json
import os
import subprocess
import sys

SHARED = os.environ.get('SHARED_DIR', os.path.join(os.path.dirname(__file__), '..', '..', 'shared'))
KITTI360 = os.path.join(SHARED, 'realdata', 'kitti360_seq_3030-3049', 'sequences', '00')
SHIPPED = os.path.join(os.path.dirname(__file__), '..', 'models', 'generalist.pt')
AXES_T = ('x', 'y', 'z')
AXES_R = ('roll', 'pitch', 'yaw')


def calibrate(args, out, extra):
    """Runs `calibrate` (or `refine` when extra[0] is 'refine'); returns its result.json."""
    command = 'calibrate'
    if extra and extra[0] == 'refine':
        command, extra = 'refine', extra[1:]
    cmd = [args.bin, command, '--out', out, '--force', '--threads', args.threads] + extra
    if command == 'calibrate' and args.model:
        cmd += ['--checkpoint', args.model]
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f'{" ".join(cmd)}: exit {r.returncode}\n{r.stderr[-2000:]}')
    return json.load(open(os.path.join(out, 'result.json')))


def stage(result, name):
    return next(s for s in result['stages'] if s['name'] == name)


def axis_errors(errors):
    """Per-axis absolute errors [cm, deg] of an `errors` block."""
    return ([errors['translation_cm'][a] for a in AXES_T],
            [errors['rotation_deg'][a] for a in AXES_R])


def in_basin(errors, t_cm=25.0, r_deg=2.5):
    t, r = axis_errors(errors)
    return max(t) <= t_cm and max(r) <= r_deg


def mean(values):
    return sum(values) / len(values) if values else float('nan')


def axis_means(rows):
    """Column means of per-trial (t[3], r[3]) rows."""
    return ([mean([t[i] for t, _ in rows]) for i in range(3)],
            [mean([r[i] for _, r in rows]) for i in range(3)])


def fmt(t, r):
    return ' / '.join(f'{v:.2f}' for v in t) + ' cm; ' + ' / '.join(f'{v:.3f}' for v in r) + ' deg'


def network_trials(args, name, frame_args, t_cm, r_deg, trials, first_seed=0):
    """Network stage alone: per trial the fused errors, the per-frame means and the time."""
    rows = []
    for trial in range(first_seed, first_seed + trials):
        out = os.path.join(args.out, name, str(trial))
        result = calibrate(args, out, frame_args + ['--perturb-t-cm', str(t_cm), '--perturb-r-deg',
                                                    str(r_deg), '--seed', str(trial),
                                                    '--refine', 'off'])
        fused = stage(result, 'fusion 1')
        network = stage(result, 'network 1')
        rows.append({'start': axis_errors(stage(result, 'start')['errors']),
                     'fused': axis_errors(fused['errors']),
                     'frames': axis_errors(network['frame_errors']) if 'frame_errors' in network
                     else axis_errors(network['errors']),
                     'basin': in_basin(fused['errors']),
                     'median': (network.get('frame_errors', network['errors'])['translation_cm']['median'],
                                network.get('frame_errors', network['errors'])['rotation_deg']['median']),
                     'seconds': result['timings_s']['network']})
    return rows


def print_network(rows, label):
    """One row; per-frame medians (L2 cm, geodesic deg) are the means of the trials' medians."""
    basin = sum(r['basin'] for r in rows)
    start, fused, frames = (axis_means([r[k] for r in rows]) for k in ('start', 'fused', 'frames'))
    med = [mean([r['median'][i] for r in rows]) for i in range(2)]
    print(f'| {label} | {len(rows)} | {basin / len(rows):.0%} | {fmt(*start)} | {fmt(*fused)} | '
          f'{fmt(*frames)} | {med[0]:.2f} cm / {med[1]:.3f} deg | '
          f'{mean([r["seconds"] for r in rows]):.1f} |', flush=True)


def part_kitti360(args):
    print('| data | trials | fused in basin | start mean | fused mean | per-frame mean | '
          'per-frame median | network s |\n|---|---|---|---|---|---|---|---|')
    frames = ['--frames', args.frames] if args.frames else []
    label = f'KITTI-360{" frames " + args.frames if args.frames else ""}, +-50 cm / +-5 deg'
    print_network(network_trials(args, 'kitti360', ['--sequence', KITTI360] + frames, 50, 5,
                                 args.trials), label)


def part_objects(args):
    print('| frame | trials | in basin | start mean | estimate mean | - | - | network s |\n'
          '|---|---|---|---|---|---|---|---|')
    for i in range(6):
        d = os.path.join(SHARED, 'realdata', f'kitti_object_{i:06d}')
        frame = ['--image', os.path.join(d, f'{i:06d}.png'), '--cloud',
                 os.path.join(d, f'{i:06d}.bin'), '--calib', os.path.join(d, f'{i:06d}.txt')]
        print_network(network_trials(args, f'object_{i}', frame, 50, 5, args.trials),
                      f'KITTI object {i:06d}')


def landed(result, reference, t_cm=1.0, r_deg=0.05):
    """The result within t_cm / r_deg of the reference on every axis (errors against the truth
    compared per axis: both are measured from the same calibration)."""
    t, r = axis_errors(result['errors_after'])
    t0, r0 = axis_errors(reference['errors_after'])
    return all(abs(a - b) <= t_cm for a, b in zip(t, t0)) and \
        all(abs(a - b) <= r_deg for a, b in zip(r, r0))


def pipeline_rows(args, name, sequence, extra, reference_extra):
    reference = calibrate(args, os.path.join(args.out, 'reference'),
                          ['refine', '--sequence', sequence, '--perturb-t-cm', '10',
                           '--perturb-r-deg', '1', '--seed', '0'] + reference_extra)
    rows = []
    for trial in range(args.trials):
        result = calibrate(args, os.path.join(args.out, name, str(trial)),
                           extra + ['--sequence', sequence, '--perturb-t-cm', '100',
                                    '--perturb-r-deg', '10', '--seed', str(trial)])
        taken = any(s['name'].startswith('fusion') and not s.get('kept_previous', True)
                    for s in result.get('stages', []))
        rows.append({'landed': landed(result, reference), 'taken': taken,
                     'final': axis_errors(result['errors_after']),
                     'seconds': result['timings_s'].get('total', 0.0)})
    return reference, rows


def print_pipeline(reference, rows, label):
    n = len(rows)
    print(f'| {label} | {n} | {sum(r["landed"] for r in rows) / n:.0%} | '
          f'{sum(r["taken"] for r in rows) / n:.0%} | {fmt(*axis_means([r["final"] for r in rows]))} | '
          f'{fmt(*axis_errors(reference["errors_after"]))} |', flush=True)


def part_calibrate(args):
    print('| pipeline | trials | landed (1 cm / 0.05 deg of the reference) | network taken | '
          'final mean | reference (from +-10 cm / +-1 deg) |\n|---|---|---|---|---|---|')
    reference, rows = pipeline_rows(args, 'calibrate', KITTI360, [], [])
    print_pipeline(reference, rows, 'calibrate, KITTI-360, +-1 m / +-10 deg')


def part_refine(args):
    print('| pipeline | trials | landed | network taken | final mean | reference |\n'
          '|---|---|---|---|---|---|')
    bounds = ['--bound-t-cm', '110', '--bound-r-deg', '11']
    reference, rows = pipeline_rows(args, 'refine', KITTI360, ['refine'] + bounds, [])
    print_pipeline(reference, rows, 'refine alone (110 cm / 11 deg bounds), KITTI-360')


def sequences(args):
    root = os.path.join(args.data, 'sequences')
    return [os.path.join(root, s) for s in sorted(os.listdir(root))][:args.trials]


def part_synthetic(args):
    print('| data | trials | fused in basin | start mean | fused mean | per-frame mean | '
          'per-frame median | network s |\n|---|---|---|---|---|---|---|---|')
    rows = []
    for i, seq in enumerate(sequences(args)):
        rows += network_trials(args, f'synthetic_{i}', ['--sequence', seq], 50, 5, 1, i)
    print_network(rows, 'held-out randomised drives, +-50 cm / +-5 deg')
    start, frames = axis_means([r['start'] for r in rows]), axis_means([r['frames'] for r in rows])
    ratios = [f / s for f, s in zip(frames[0] + frames[1], start[0] + start[1])]
    print('per-frame mean / start mean, x y z roll pitch yaw: ' +
          ' '.join(f'{v:.2f}' for v in ratios))


def part_synthcal(args):
    print('| drive | start | final | success (2 cm / 0.2 deg every axis) |\n|---|---|---|---|')
    finals = []
    for i, seq in enumerate(sequences(args)):
        result = calibrate(args, os.path.join(args.out, f'synthcal_{i}'),
                           ['--sequence', seq, '--perturb-t-cm', '100', '--perturb-r-deg', '10',
                            '--seed', str(i), '--deskew', 'off'])
        t, r = axis_errors(result['errors_after'])
        finals.append((t, r))
        ok = max(t) <= 2.0 and max(r) <= 0.2
        print(f'| {i:02d} | {fmt(*axis_errors(result["errors_before"]))} | {fmt(t, r)} | {ok} |',
              flush=True)
    ok = sum(max(t) <= 2.0 and max(r) <= 0.2 for t, r in finals)
    print(f'mean {fmt(*axis_means(finals))}; success {ok}/{len(finals)}')


def eval_means(args, out, extra):
    """`eval` on the KITTI-360 drive; returns (initial, model) paper-format means and ms/frame."""
    root = os.path.dirname(os.path.dirname(KITTI360))
    cmd = [args.bin, 'eval', '--data', root, '--preset', 'synthetic', '--split', 'test',
           '--max-t-cm', '50', '--max-r-deg', '5', '--overlays', '0', '--out', out,
           '--threads', args.threads] + extra
    cmd += ['--checkpoint', args.model or SHIPPED]  # eval has no default model
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f'{" ".join(cmd)}: exit {r.returncode}\n{r.stderr[-2000:]}')
    m = json.load(open(os.path.join(out, 'metrics.json')))
    return ((m['initial']['translation_cm']['mean'], m['initial']['rotation_deg']['mean']),
            (m['translation_cm']['mean'], m['rotation_deg']['mean']), m['latency_ms']['network'])


def part_offset(args):
    print('| images | seeds | initial Mean | model Mean | network ms/frame |\n|---|---|---|---|---|')
    results = {}
    for offset in (0, 10):
        rows = [eval_means(args, os.path.join(args.out, f'offset_{offset}_{seed}'),
                           ['--seed', str(seed), '--image-offset', str(offset)])
                for seed in (1, 2, 3)]
        init = [mean([r[0][i] for r in rows]) for i in range(2)]
        model = [mean([r[1][i] for r in rows]) for i in range(2)]
        results[offset] = model
        print(f'| offset {offset} | 3 | {init[0]:.2f} cm / {init[1]:.3f} deg | '
              f'{model[0]:.2f} cm / {model[1]:.3f} deg | {mean([r[2] for r in rows]):.0f} |',
              flush=True)
    print(f'offset 10 / offset 0: translation {results[10][0] / results[0][0]:.2f}x, '
          f'rotation {results[10][1] / results[0][1]:.2f}x (camera use: at least 2x)')


def main():
    p = argparse.ArgumentParser()
    p.add_argument('bin')
    p.add_argument('out')
    p.add_argument('part', choices=['kitti360', 'objects', 'calibrate', 'refine', 'synthetic',
                                    'synthcal', 'offset'])
    p.add_argument('--model', default=None, help='checkpoint (default: the shipped model)')
    p.add_argument('--trials', type=int, default=20)
    p.add_argument('--data', default=None)
    p.add_argument('--frames', default=None, help='kitti360: frames A:B of the drive')
    p.add_argument('--threads', default=str(os.cpu_count()))
    args = p.parse_args()
    os.makedirs(args.out, exist_ok=True)
    globals()['part_' + args.part](args)


if __name__ == '__main__':
    main()
