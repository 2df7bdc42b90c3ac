"""What the study scripts share: running the binary, and making a sensor's synthetic drives."""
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
