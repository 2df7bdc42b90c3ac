#!/usr/bin/env python3
"""Study: does a KITTI odometry sequence give the same refinement through every calibration
format that can describe it (docs/experiments/camera_models.md)?

Writes the sequence's camera (its K and T_cam_lidar, as `calibformer project --json` reads them
from calib.txt) as a rig.yaml, an OpenCV YAML, a Kalibr camchain (each with T_cam_lidar) and a
ROS camera_info (no extrinsic: refined with --init at the calib.txt trial's start and --gt
calib.txt), refines each as `refine --sequence S --perturb-t-cm T --perturb-r-deg R --seed N`
does, and prints a table of each run's Mean errors and of its T_cam_lidar's largest difference
from the calib.txt run's.
  scripts/study_calib_formats.py BIN SEQUENCE OUT [--t-cm 10] [--r-deg 1] [--seed 3]
      [--perspective KITTI-360/perspective.txt]
BIN: a calibformer binary (the torch-free build's is enough).
"""
import argparse
import json
import os
import subprocess

from studylib import run


def camera_of(binary, seq, out):
    """`calibformer project --json` on the sequence's first frame: the image size and the
    T_cam_lidar that calibformer reads from calib.txt (K comes from read_K)."""
    first = sorted(os.listdir(os.path.join(seq, 'velodyne')))[0]
    stem = os.path.splitext(first)[0]
    r = subprocess.run([binary, 'project', '--image', os.path.join(seq, 'image_2', stem + '.png'),
                        '--cloud', os.path.join(seq, 'velodyne', first), '--calib',
                        os.path.join(seq, 'calib.txt'), '--out', os.path.join(out, 'project.png'),
                        '--json'], check=True, capture_output=True, text=True)
    return json.loads(r.stdout)


def rows(T, indent):
    return ''.join(f'{indent}- [{", ".join(repr(v) for v in row)}]\n' for row in T)


def write_rig(path, seq, K, size, T):
    with open(path, 'w') as f:
        f.write('cameras:\n  - name: cam0\n'
                f'    images: {os.path.join(seq, "image_2")}\n    model: pinhole\n'
                f'    size: [{size[0]}, {size[1]}]\n'
                f'    intrinsics: [{K[0][0]!r}, {K[1][1]!r}, {K[0][2]!r}, {K[1][2]!r}]\n'
                '    T_cam_lidar:\n' + rows(T, '      ') +
                f'lidar:\n  scans: {os.path.join(seq, "velodyne")}\n  format: auto\n'
                '  elevation_offset_deg: 0\n')


def opencv_matrix(name, r, c, values):
    data = ', '.join(repr(v) for v in values)
    return f'{name}: !!opencv-matrix\n   rows: {r}\n   cols: {c}\n   dt: d\n   data: [ {data} ]\n'


def write_opencv(path, K, size, T):
    with open(path, 'w') as f:
        f.write('%YAML:1.0\n---\n' f'image_width: {size[0]}\nimage_height: {size[1]}\n' +
                opencv_matrix('camera_matrix', 3, 3, sum(K, [])) +
                opencv_matrix('distortion_coefficients', 1, 5, [0.0] * 5) +
                opencv_matrix('T_cam_lidar', 4, 4, sum(T, [])))


def write_kalibr(path, K, size, T):
    with open(path, 'w') as f:
        f.write('cam0:\n  camera_model: pinhole\n'
                f'  intrinsics: [{K[0][0]!r}, {K[1][1]!r}, {K[0][2]!r}, {K[1][2]!r}]\n'
                '  distortion_model: radtan\n  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]\n'
                f'  resolution: [{size[0]}, {size[1]}]\n  T_cam_lidar:\n' + rows(T, '    '))


def write_ros(path, K, size):
    def block(name, r, c, values):
        return f'{name}:\n  rows: {r}\n  cols: {c}\n  data: [{", ".join(repr(v) for v in values)}]\n'
    P = [K[0] + [0.0], K[1] + [0.0], K[2] + [0.0]]
    with open(path, 'w') as f:
        f.write(f'image_width: {size[0]}\nimage_height: {size[1]}\ncamera_name: cam0\n' +
                block('camera_matrix', 3, 3, sum(K, [])) + 'distortion_model: plumb_bob\n' +
                block('distortion_coefficients', 1, 5, [0.0] * 5) +
                block('rectification_matrix', 3, 3, [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]) +
                block('projection_matrix', 3, 4, sum(P, [])))


def refine(binary, out, name, inputs, trial, threads, result='result.json'):
    """Runs one refinement (kept when its result exists); returns its result."""
    folder = os.path.join(out, name)
    if not os.path.exists(os.path.join(folder, result)):
        run([binary, 'refine', *inputs, *trial, '--out', folder, '--threads', threads])
    with open(os.path.join(folder, result)) as f:
        return json.load(f)


def max_difference(a, b):
    return max(abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb))


def cases(args, out):
    """Writes the camera in every format into OUT; returns the sequence's absolute path, the
    trial's perturbation flags and the written files' paths by name."""
    seq = os.path.abspath(args.sequence)
    cam = camera_of(args.binary, seq, out)
    K, size, T = read_K(seq), cam['image_size'], cam['T_cam_lidar']
    perturb = ['--perturb-t-cm', str(args.t_cm), '--perturb-r-deg', str(args.r_deg),
               '--seed', str(args.seed)]
    paths = {n: os.path.join(out, n) for n in ('rig.yaml', 'opencv.yaml', 'camchain.yaml',
                                                'camera_info.yaml')}
    write_rig(paths['rig.yaml'], seq, K, size, T)
    write_opencv(paths['opencv.yaml'], K, size, T)
    write_kalibr(paths['camchain.yaml'], K, size, T)
    write_ros(paths['camera_info.yaml'], K, size)
    return seq, perturb, paths


def read_K(seq):
    """K of calib.txt's P2 (the camera calibformer refines in a KITTI odometry sequence)."""
    with open(os.path.join(seq, 'calib.txt')) as f:
        for line in f:
            if line.startswith('P2:'):
                p = [float(v) for v in line.split()[1:]]
                return [p[0:3], p[4:7], p[8:11]]
    raise SystemExit(f'{seq}/calib.txt: no P2 line')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('binary')
    ap.add_argument('sequence')
    ap.add_argument('out')
    ap.add_argument('--t-cm', type=float, default=10)
    ap.add_argument('--r-deg', type=float, default=1)
    ap.add_argument('--seed', type=int, default=3)
    ap.add_argument('--perspective', help="KITTI-360's calibration/perspective.txt of the "
                    'sequence (calib_cam_to_velo.txt beside it): refined as one more format')
    args = ap.parse_args()
    threads = str(os.cpu_count())
    os.makedirs(args.out, exist_ok=True)
    seq, perturb, paths = cases(args, args.out)
    base = refine(args.binary, args.out, 'calib.txt', ['--sequence', seq], perturb, threads)
    start = os.path.join(args.out, 'start.json')
    with open(start, 'w') as f:
        json.dump({'T_cam_lidar': base['start']['T_cam_lidar']}, f)
    runs = [('calib.txt', base),
            ('rig.yaml', refine(args.binary, args.out, 'rig', ['--rig', paths['rig.yaml']],
                                perturb, threads, 'cam0/result.json')),
            ('OpenCV YAML', refine(args.binary, args.out, 'opencv', ['--sequence', seq, '--calib',
                                   paths['opencv.yaml']], perturb, threads)),
            ('Kalibr camchain', refine(args.binary, args.out, 'kalibr', ['--sequence', seq,
                                       '--calib', paths['camchain.yaml']], perturb, threads)),
            ('ROS camera_info', refine(args.binary, args.out, 'ros', ['--sequence', seq, '--calib',
                                       paths['camera_info.yaml'], '--init', start, '--gt',
                                       os.path.join(seq, 'calib.txt')], [], threads))]
    if args.perspective:
        runs.append(('KITTI-360 perspective.txt', refine(
            args.binary, args.out, 'perspective', ['--sequence', seq, '--calib',
                                                   os.path.abspath(args.perspective)],
            perturb, threads)))
    print('| format | Mean translation (cm) | Mean rotation (deg) | max |T - T(calib.txt)| |')
    print('|---|---|---|---|')
    for name, r in runs:
        e = r['errors_after']
        print(f'| {name} | {e["translation_cm"]["mean"]:.6f} | {e["rotation_deg"]["mean"]:.6f} | '
              f'{max_difference(r["T_cam_lidar"], base["T_cam_lidar"]):.1e} |')


if __name__ == '__main__':
    main()
