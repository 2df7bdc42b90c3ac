"""What the study scripts share: running the binary, making a sensor's synthetic drives, and
tallying a held translation's rotation sigma."""
import json
import math
import os
import subprocess
import sys


def run(cmd):
    """Runs cmd quietly; exits naming it, with its last stderr, when it fails."""
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f'{" ".join(cmd)}: exit {r.returncode}\n{r.stderr[-2000:]}')


def synthetic_drives(binary, out, sensor, drives, frames, seed, threads):
    """OUT/data_SENSOR: `synth --lidar SENSOR` drives (made when missing); returns the folder."""
    data = os.path.join(out, 'data_' + sensor)
    if not os.path.exists(os.path.join(data, 'synth.json')):
        run([binary, 'synth', '--out', data, '--sequences', str(drives), '--frames', str(frames),
             '--seed', str(seed), '--lidar', sensor, '--quiet', '--threads', threads])
    return data


def _median(values):
    values = sorted(values)
    return values[len(values) // 2] if values else float('nan')


def held_sigma_line(label, result_paths):
    """A table row on the rotation's 1-sigma of the taken trials of `result_paths` (kept runs of
    `refine`, the translation held): the share of axis-trials whose |error| lies within 2 sigma
    and the median sigma over the median |error|, without and with the held translation's part
    (`uncertainty.held_translation_deg`, docs/experiments/refine_held_sigma.md)."""
    axes = ('roll', 'pitch', 'yaw')
    rows = []  # (sigma, sigma without the held part, |error|) per axis-trial
    for path in result_paths:
        j = json.load(open(path))
        if not j['determined'] or j['sigma_deg']['roll'] is None:
            continue
        held = j['uncertainty'].get('held_translation_deg', {})
        for axis in axes:
            s = j['sigma_deg'][axis]
            h = held.get(axis, 0.0)
            error = j['errors_after']['rotation_deg'][axis]
            rows.append((s, math.sqrt(max(0.0, s * s - h * h)), error))
    if not rows:
        return f'| {label} | 0 | - | - |'
    error = _median([e for _, _, e in rows])

    def cells(k):
        within = sum(r[2] <= 2 * r[k] for r in rows) / len(rows)
        return f'{within:.0%} / {_median([r[k] for r in rows]) / error:.2f}'
    return f'| {label} | {len(rows)} | {cells(1)} | {cells(0)} |'


HELD_SIGMA_HEADER = ('| data | axis-trials | without the held part: within 2 sigma / sigma '
                     'over error | with it |\n|---|---|---|---|')
