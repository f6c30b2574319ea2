"""Unbalance response against ROSS: the same rotors as ``ross_compare.py`` (the
single-shaft rotor with two disks, damped bearings; the spur gear pair), the same
unbalance, ROSS's ``run_unbalance_response`` against our ``response`` command.

For every probe (x and y at the unbalanced disk, x and y at the other disk or
the wheel) it reports the largest amplitude difference over the sweep relative to
the largest amplitude of that probe, the largest phase difference where the
amplitude is above 5 % of its largest value, and the speed of the largest
amplitude in each code. ``--check`` exits 1 when an amplitude differs by more
than ``--tol`` or a phase by more than ``--phase-tol-deg``.

Needs: pip install -r benches/peer/requirements.txt
"""
import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ross_compare as rc  # noqa: E402

# (model, unbalance (shaft, node, m·e kg·m, phase rad), probes (shaft, node), ROSS node
# offset of each shaft, speed range rpm, steps).
CASES = {
    "single": {
        "spec": dict(rc.MODELS["single"], bearings=[
            (s, n, kx, ky, 2.0e3, 2.5e3, kz)
            for s, n, kx, ky, _, _, kz in rc.MODELS["single"]["bearings"]]),
        "unbalance": ("s", 16, 1.0e-4, 0.5),
        "probes": [("s", 16), ("s", 33)],
        "offset": {"s": 0},
        "rpm": (500.0, 6000.0),
        "steps": 111,
    },
    "spur": {
        "spec": rc.MODELS["spur"],
        "unbalance": ("pinion", 4, 1.0e-4, 0.0),
        "probes": [("pinion", 4), ("wheel", 20)],
        "offset": {"pinion": 0, "wheel": 25},
        "rpm": (500.0, 20000.0),
        "steps": 111,
    },
}


def ours(binary, yaml_path, case):
    s, n, me, ph = case["unbalance"]
    lo, hi = case["rpm"]
    cmd = [binary, "response", "--model", str(yaml_path), "--format", "json", "--quiet",
           "--load-nm", "0", "--from-rpm", repr(lo), "--to-rpm", repr(hi),
           "--steps", str(case["steps"]),
           "--unbalance", f"{s}:{n}:{me * 1e6!r}:{math.degrees(ph)!r}"]
    for ps, pn in case["probes"]:
        cmd += ["--probe", f"{ps}:{pn}:x", "--probe", f"{ps}:{pn}:y"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def ross(case):
    rotor = rc.ross_model(case["spec"])
    s, n, me, ph = case["unbalance"]
    lo, hi = case["rpm"]
    w = np.linspace(rc.rpm_to_rad_s(lo), rc.rpm_to_rad_s(hi), case["steps"])
    r = rotor.run_unbalance_response(node=[case["offset"][s] + n], unbalance_magnitude=[me],
                                     unbalance_phase=[ph], frequency=w)
    nd = rotor.number_dof
    out = []
    for ps, pn in case["probes"]:
        g = case["offset"][ps] + pn
        out.append(r.forced_resp[g * nd + 0])
        out.append(r.forced_resp[g * nd + 1])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", required=True, help="path to the geared_rotor_monitor binary")
    ap.add_argument("--tol", type=float, default=2e-3,
                    help="largest amplitude difference relative to the probe's largest amplitude")
    ap.add_argument("--phase-tol-deg", type=float, default=0.5)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    worst_amp, worst_phase = 0.0, 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for name, case in CASES.items():
            path = Path(tmp) / f"{name}.yaml"
            path.write_text(rc.our_yaml(case["spec"]))
            mine = ours(args.bin, path, case)
            theirs = ross(case)
            speeds = np.array(mine["speeds_rpm"])
            for probe, ref in zip(mine["probes"], theirs):
                a = np.array(probe["amplitude_um"]) * 1e-6
                p = np.radians(np.array(probe["phase_deg"]))
                ra, rp = np.abs(ref), np.angle(ref)
                scale = ra.max()
                d_amp = float(np.max(np.abs(a - ra)) / scale)
                big = ra > 0.05 * scale
                d_ph = np.degrees(np.abs(np.angle(np.exp(1j * (p - rp)))))
                d_ph = float(d_ph[big].max()) if big.any() else 0.0
                worst_amp, worst_phase = max(worst_amp, d_amp), max(worst_phase, d_ph)
                print(f"{name:7s} {probe['name']:14s} max {scale * 1e6:10.4f} µm at "
                      f"{speeds[np.argmax(ra)]:7.1f} rpm (ROSS) / {speeds[np.argmax(a)]:7.1f} rpm (ours); "
                      f"amplitude diff {d_amp:.2e} of max, phase diff {d_ph:.3f}°")
    print(f"worst amplitude difference {worst_amp:.2e} of the probe maximum, worst phase {worst_phase:.3f}°")
    if args.check and (worst_amp > args.tol or worst_phase > args.phase_tol_deg):
        print("FAIL: beyond tolerance", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
