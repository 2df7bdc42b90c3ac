#!/usr/bin/env python3
"""Never quietly worse, on single real frames (docs/experiments/determinacy.md).

Every frame of the real data in SHARED/realdata is refined alone from +-T cm / +-R deg (SEEDS
starts a frame: seed 100 * (frame's index in its set + 1) + 1..SEEDS), the translation held as
`refine --translation auto` holds it on one frame:
- the KITTI object frames 000000-000005 (64-beam HDL-64E, 1242 x 375);
- every frame of the KITTI-360 dev sequence and of the KITTI raw drive (`--frames F:F+1`);
- the three nuScenes cameras of the 32-beam keyframe.
Each trial's `result.json` is kept under OUT/RUN; the table gives, per trial, the determinacy
statistics (edge samples, prominence, relative height), the start's and the optimiser's
rotation error against the reference, and the verdict; then per set the flagged share, the taken
trials that end worse than their start, and how often the rotation's 1-sigma covers the error
(docs/experiments/refine_held_sigma.md). `--retally` reads the kept runs again
and counts what other thresholds would have taken.

  scripts/study_real_frames.py BIN OUT [--shared ../shared] [--seeds 2] [--t-cm 5] [--r-deg 0.5]
      [--sets object,kitti360,raw,nuscenes] [--retally "EDGES:HEIGHT:PROMINENCE ..."]
"""
import argparse
import glob
import json
import os

from studylib import HELD_SIGMA_HEADER, held_sigma_line, run


def object_trials(real):
    for n in ['000000', '000001', '000002', '000003', '000004', '000005']:
        d = os.path.join(real, f'kitti_object_{n}')
        yield f'object_{n}', ['--image', f'{d}/{n}.png', '--cloud', f'{d}/{n}.bin',
                              '--calib', f'{d}/{n}.txt']


def sequence_trials(name, seq):
    count = len(glob.glob(os.path.join(seq, 'velodyne', '*.bin')))
    for f in range(count):
        yield f'{name}_{f:02d}', ['--sequence', seq, '--frames', f'{f}:{f + 1}']


def nuscenes_trials(real):
    d = os.path.join(real, 'nuscenes_n015_3cams')
    cloud = glob.glob(os.path.join(d, '*LIDAR_TOP*.pcd.bin'))[0]
    for cam in ['CAM_FRONT_RIGHT', 'CAM_BACK_RIGHT', 'CAM_BACK_LEFT']:
        image = glob.glob(os.path.join(d, f'*__{cam}__*.jpg'))[0]
        yield f'nuscenes_{cam}', ['--image', image, '--cloud', cloud, '--calib',
                                  os.path.join(d, f'calib_{cam}_kitti_format_derived.txt')]


def trials(real, sets):
    """(name, refine arguments) of every frame of the sets, each set's frames in order."""
    makers = {
        'object': lambda: object_trials(real),
        'kitti360': lambda: sequence_trials(
            'kitti360', os.path.join(real, 'kitti360_seq_3030-3049', 'sequences', '00')),
        'raw': lambda: sequence_trials(
            'raw', os.path.join(real, 'kitti_raw_2011_09_26_seq20', 'sequences', '00')),
        'nuscenes': lambda: nuscenes_trials(real),
    }
    for s in sets:
        yield from makers[s]()


def set_of(run_name):
    """The set a trial belongs to: object, kitti360, raw or nuscenes."""
    return run_name.split('_')[0]


def rotation(e):
    return e['rotation_deg']['geodesic_mean']


def record(path):
    j = json.load(open(path))
    d = j['determinacy']
    return {
        'path': path, 'run': os.path.basename(os.path.dirname(path)),
        'edges': d['edge_samples'], 'prominence': d['prominence'], 'height': d['relative_height'],
        'start': rotation(j['errors_before']),
        'estimate': rotation(j.get('errors_refined', j['errors_after'])),
        'determined': j['determined'],
    }


def taken_by(r, rule):
    """Whether `rule` (edges, height, prominence) takes the trial; None: the product's test."""
    if rule is None:
        return r['determined']
    edges, height, prominence = rule
    return r['edges'] >= edges and r['height'] >= height and r['prominence'] >= prominence


def by_set(records):
    groups = {}
    for r in records:
        groups.setdefault(set_of(r['run']), []).append(r)
    return sorted(groups.items())


def summary(records, rule, label):
    for name, rs in by_set(records):
        taken = [r for r in rs if taken_by(r, rule)]
        worse_all = sum(r['estimate'] > r['start'] for r in rs)
        worse_taken = sum(r['estimate'] > r['start'] for r in taken)
        flagged = len(rs) - len(taken)
        print(f'| {label} | {name} | {len(rs)} | {flagged} ({flagged / len(rs):.0%}) | '
              f'{worse_taken} of {len(taken)} ({worse_taken / max(len(taken), 1):.0%}) | '
              f'{worse_all} ({worse_all / len(rs):.0%}) |')


def main():
    p = argparse.ArgumentParser()
    p.add_argument('bin')
    p.add_argument('out')
    p.add_argument('--shared', default=os.path.join(os.path.dirname(__file__), '..', '..',
                                                    'shared'))
    p.add_argument('--seeds', type=int, default=2)
    p.add_argument('--t-cm', default='5')
    p.add_argument('--r-deg', default='0.5')
    p.add_argument('--sets', default='object,kitti360,raw,nuscenes')
    p.add_argument('--threads', default=str(os.cpu_count()))
    p.add_argument('--retally', default='', help='rules EDGES:HEIGHT:PROMINENCE, space apart')
    a = p.parse_args()
    real = os.path.join(a.shared, 'realdata')
    if not a.retally:
        index = {}
        for name, args in trials(real, a.sets.split(',')):
            i = index[set_of(name)] = index.get(set_of(name), 0) + 1
            for k in range(1, a.seeds + 1):
                seed = 100 * i + k
                out = os.path.join(a.out, f'{name}_s{k}')
                if not os.path.exists(os.path.join(out, 'result.json')):
                    run([a.bin, 'refine', *args, '--perturb-t-cm', a.t_cm, '--perturb-r-deg',
                         a.r_deg, '--seed', str(seed), '--out', out, '--force', '--threads',
                         a.threads])
    records = [record(f) for f in sorted(glob.glob(os.path.join(a.out, '*', 'result.json')))]
    print('| run | edge samples | prominence | relative height | start [deg] | estimate [deg] | '
          'determined |')
    print('|---|---|---|---|---|---|---|')
    for r in records:
        print(f"| {r['run']} | {r['edges']} | {r['prominence']:.2f} | {r['height']:.3f} | "
              f"{r['start']:.3f} | {r['estimate']:.3f} | {r['determined']} |")
    print()
    print('| rule (edges:height:prominence) | data | trials | flagged | worse, of the taken | '
          'worse, had all been taken |')
    print('|---|---|---|---|---|---|')
    summary(records, None, 'the product\'s')
    for text in a.retally.split():
        summary(records, tuple(float(x) for x in text.split(':')), text)
    print()
    print(HELD_SIGMA_HEADER)
    for name, rs in by_set(records):
        print(held_sigma_line(name, [r['path'] for r in rs]))


if __name__ == '__main__':
    main()
