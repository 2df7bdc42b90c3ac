#!/usr/bin/env python3
"""Builds tests/fixtures/kitti_odometry_2011_09_26/calib.txt from the KITTI raw calibration.

The output is a KITTI odometry calib.txt: P0..P3 = P_rect_00..03 and Tr = R_rect_00 * [R | T]
(LiDAR -> rectified camera 0), every number printed with %.12e.

KITTI prints its rotations with 7 digits, so they are orthonormal only to about 1e-7. The C++
readers re-orthonormalise every rotation they parse (SVD polar factor); this script does the same
(Newton iteration to the same polar factor) before folding, so that the fixture describes the same
rigid calibration as the raw files: the odometry and raw readers then agree to ~1e-13. Folding the
raw 7-digit matrices would move Tr's translation by ~1e-8 m.

Usage (from the repository root; standard library only):
  python3 scripts/make_odometry_calib_fixture.py \
      [--raw ../shared/realdata/kitti_raw_2011_09_26_000000] \
      [--out tests/fixtures/kitti_odometry_2011_09_26/calib.txt]
"""
import argparse
import os


def read_keys(path, wanted):
    values = {}
    with open(path) as f:
        for line in f:
            key, _, rest = line.partition(":")
            if key.strip() in wanted:
                values[key.strip()] = [float(v) for v in rest.split()]
    missing = [k for k in wanted if k not in values]
    if missing:
        raise SystemExit(f"{path}: missing keys {missing}")
    return values


def rows(v, n_cols):
    return [v[i:i + n_cols] for i in range(0, len(v), n_cols)]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
            for i in range(len(a))]


def transpose(a):
    return [list(r) for r in zip(*a)]


def inverse3(m):
    (a, b, c), (d, e, f), (g, h, i) = m
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    adj = [[e * i - f * h, c * h - b * i, b * f - c * e],
           [f * g - d * i, a * i - c * g, c * d - a * f],
           [d * h - e * g, b * g - a * h, a * e - b * d]]
    return [[x / det for x in r] for r in adj]


def orthonormalize(r):
    """Closest rotation (polar factor): Q <- (Q + Q^-T) / 2 converges quadratically."""
    q = r
    for _ in range(10):
        q_inv_t = transpose(inverse3(q))
        q = [[(q[i][j] + q_inv_t[i][j]) / 2 for j in range(3)] for i in range(3)]
    return q


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--raw", default=os.path.join(
        root, "..", "shared", "realdata", "kitti_raw_2011_09_26_000000"))
    parser.add_argument("--out", default=os.path.join(
        root, "tests", "fixtures", "kitti_odometry_2011_09_26", "calib.txt"))
    args = parser.parse_args()

    p_keys = [f"P_rect_0{i}" for i in range(4)]
    cam = read_keys(os.path.join(args.raw, "calib_cam_to_cam.txt"), p_keys + ["R_rect_00"])
    velo = read_keys(os.path.join(args.raw, "calib_velo_to_cam.txt"), ["R", "T"])

    r_rect = orthonormalize(rows(cam["R_rect_00"], 3))
    r = orthonormalize(rows(velo["R"], 3))
    rt = [r[i] + [velo["T"][i]] for i in range(3)]  # [R | T], 3x4
    tr = matmul(r_rect, rt)

    def line(key, values):
        return key + ": " + " ".join("%.12e" % v for v in values) + "\n"

    text = "".join(line(f"P{i}", cam[k]) for i, k in enumerate(p_keys))
    text += line("Tr", [v for row in tr for v in row])
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as f:
        f.write(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
