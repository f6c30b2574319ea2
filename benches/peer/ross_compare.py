#!/usr/bin/env python3
"""Same models in ROSS (ross-rotordynamics) and geared_rotor_monitor: frequencies and times.

Builds a single-shaft rotor of 50 nodes (300 DOF) with two disks on two bearings in
both codes, runs a 12-mode modal solve in each, and prints both frequency lists,
their largest relative difference and both wall times (median of several runs).
ROSS is timed on its `run_modal` call alone (model already built); ours on the whole
`modal` command (process start, file parsing, assembly, solve, output), so the ratio
is conservative.

Usage: python benches/peer/ross_compare.py --bin target/release/geared_rotor_monitor
Needs: pip install ross-rotordynamics "plotly<6" (ROSS 2.3 fails to import with plotly 6+).
"""
import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

E, RHO, NU = 2.1e11, 7800.0, 0.3
G = E / (2.0 * (1.0 + NU))
L_TOTAL, D_SHAFT, ELEMENTS = 1.5, 0.05, 49
DISKS = [(16, 20.0, 0.15, 0.28), (33, 15.0, 0.10, 0.18)]  # node, m kg, Id, Ip
BEARINGS = [(0, 1.0e7, 1.2e7), (ELEMENTS, 1.0e7, 1.2e7)]  # node, kxx, kyy
AXIAL_KZZ = 1.0e8
SPEED_RPM = 3000.0


def ross_rotor():
    import ross as rs

    steel = rs.Material(name="steel_peer", rho=RHO, E=E, G_s=G)
    le = L_TOTAL / ELEMENTS
    shaft = [
        rs.ShaftElement(L=le, idl=0.0, odl=D_SHAFT, material=steel, shear_effects=True,
                        rotary_inertia=True, gyroscopic=True, shear_method_calc="cowper")
        for _ in range(ELEMENTS)
    ]
    disks = [rs.DiskElement(n=n, m=m, Id=i_d, Ip=i_p) for n, m, i_d, i_p in DISKS]
    bearings = [
        rs.BearingElement(n=n, kxx=kx, kyy=ky, cxx=0.0, cyy=0.0, kzz=AXIAL_KZZ if i == 0 else 0.0)
        for i, (n, kx, ky) in enumerate(BEARINGS)
    ]
    return rs.Rotor(shaft, disks, bearings)


def our_yaml():
    disks = "\n".join(
        f"  - {{ name: d{n}, at: {{ shaft: s, node: {n} }}, mass_kg: {m}, diametral_inertia_kg_m2: {i_d}, polar_inertia_kg_m2: {i_p} }}"
        for n, m, i_d, i_p in DISKS
    )
    bearings = "\n".join(
        f"  - {{ name: b{n}, at: {{ shaft: s, node: {n} }}, stiffness: {{ x_x: {kx}, y_y: {ky}"
        + (f", z_z: {AXIAL_KZZ}" if i == 0 else "") + " } }"
        for i, (n, kx, ky) in enumerate(BEARINGS)
    )
    elements = "\n".join(
        f"      - {{ length_mm: {1000.0 * L_TOTAL / ELEMENTS!r}, outer_diameter_mm: {1000.0 * D_SHAFT} }}"
        for _ in range(ELEMENTS)
    )
    return f"""name: ROSS peer rotor
reference_shaft: s
materials:
  steel: {{ youngs_modulus_pa: {E}, shear_modulus_pa: {G!r}, density_kg_m3: {RHO} }}
shafts:
  - name: s
    material: steel
    elements:
{elements}
disks:
{disks}
bearings:
{bearings}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 6000, trip_speed_rpm: 6600 }}
"""


def median_time(fn, runs):
    times, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True, help="path to the geared_rotor_monitor binary")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--modes", type=int, default=12)
    ap.add_argument("--solver", default="fast", choices=["fast", "dense"])
    args = ap.parse_args()

    rotor = ross_rotor()
    omega = SPEED_RPM * 3.141592653589793 / 30.0
    # ROSS caches results per speed: nudge the speed each run so every call solves.
    nudge = iter(range(10**6))
    t_ross, modal = median_time(
        lambda: rotor.run_modal(speed=omega + 1e-9 * next(nudge), num_modes=2 * args.modes + 12), args.runs)
    # ROSS returns both roots of each pair and the rigid-body torsion root; keep distinct
    # non-zero natural frequencies in Hz.
    ross_hz = sorted(w / (2 * 3.141592653589793) for w in modal.wn if w > 1e-3)[: args.modes]

    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "peer.yaml"
        model.write_text(our_yaml())
        cmd = [args.bin, "modal", "--model", str(model), "--speed-rpm", str(SPEED_RPM),
               "--modes", str(args.modes + 1), "--format", "json", "--solver", args.solver]

        def ours():
            r = subprocess.run(cmd, capture_output=True, text=True, check=True)
            return json.loads(r.stdout)

        t_ours, result = median_time(ours, args.runs)
    ours_hz = [m["frequency_hz"] for m in result["modes"] if not m["rigid_body"]][: args.modes]

    print(f"model: single-shaft rotor, {ELEMENTS + 1} nodes, {result['dof']} DOF, {SPEED_RPM} rpm")
    print(f"{'mode':>4} {'ROSS Hz':>14} {'ours Hz':>14} {'rel diff':>10}")
    worst = 0.0
    for k, (a, b) in enumerate(zip(ross_hz, ours_hz)):
        rel = abs(a - b) / a
        worst = max(worst, rel)
        print(f"{k:>4} {a:>14.6f} {b:>14.6f} {rel:>10.2e}")
    print(f"largest relative difference: {worst:.2e}")
    print(f"ROSS run_modal median: {1e3 * t_ross:.1f} ms; ours (whole command) median: {1e3 * t_ours:.1f} ms; "
          f"speed-up {t_ross / t_ours:.1f}x")
    return 0 if worst < 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main())
