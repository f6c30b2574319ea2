#!/usr/bin/env python3
"""Same models in ROSS (ross-rotordynamics) and geared_rotor_monitor: frequencies and times.

Two models, each described once below and written out for both codes:

* ``single``: a single-shaft rotor of 50 nodes (300 DOF), two disks on two bearings;
* ``spur``: a spur gear pair, two shafts of 25 nodes each (300 DOF), a gear and a
  disk on each shaft, two damped bearings per shaft, one constant-stiffness mesh
  (ROSS ``GearElement`` + ``MultiRotor``; ours a ``gear_sets`` entry of type spur).

Two tasks per model: a modal solve for the lowest 12 modes at one speed, and a
21-speed Campbell diagram (12 modes per speed). Each code gets the same inputs; the
frequencies are compared mode by mode (nearest match, one to one) and the wall
times are medians of ``--runs`` repetitions:

* ROSS: the ``run_modal`` / ``run_campbell`` call alone, the rotor object already
  built (ROSS assembles its matrices inside these calls).
* ours, process: the whole CLI command (process start, YAML parsing, assembly,
  solve, JSON output), which is conservative.
* ours, in-process: the ``timing.solve_ms`` the command reports with ``--timing``
  (operating point + eigen-solution; for ``campbell`` the sweep and mode tracking).

Also the CPU time of each (all threads; the machine is shared, so wall times are
noisy), and ``--threads N`` limits both codes (BLAS for ROSS, rayon for ours).

What is matched between the codes:

* shaft elements: Timoshenko with shear (ROSS ``shear_method_calc="cowper"``, the
  same shear coefficient as ours), rotary inertia and gyroscopics, E, rho and G
  given explicitly to both;
* disks and gears: rigid bodies (m, Id, Ip) at nodes. Our gear sets carry no
  inertia unless ``body_bore_diameter_mm`` is given, so the ROSS ``GearElement``
  inertias are disks at the gear nodes here;
* bearings: kxx, kyy, cxx, cyy, and an axial kzz on one bearing per shaft;
* mesh: constant stiffness k along the line of action, no mesh damping (ROSS has
  none in a modal solve). ROSS (orientation 0) couples the gears by k v v^T with
  v = (sin a, cos a, 0, 0, 0, r_p cos a) for the driving gear and
  (-sin a, -cos a, 0, 0, 0, -r_p cos a) for the driven one; ours (centre line
  along +x, drive a_positive) has the same line of action and base radius
  r_b = r_p cos a, with pitch diameter z m in both. The one difference: ROSS's
  driven-gear torsion term has the opposite sign (its kinematics
  theta_z2 = +(r1/r2) theta_z1, ours -(r1/r2)). For a spur mesh theta_z of the
  driven shaft couples to nothing else (bearings have no theta_z terms), so
  flipping the sign of every theta_z of that shaft maps one model onto the
  other: the eigenvalues are the same. ROSS's helix trick (helix_angle - pi)
  leaves an axial/tilt term of relative size 1e-16: negligible;
* speed ratio: the driven shaft turns at -z1/z2 in both (ROSS scales its G by it);
* no excitation orders in our model: ROSS's ``run_campbell`` computes no critical
  speeds, so ours refines none either.

``--check`` runs each task once and only checks agreement (exit code 1 when a
frequency differs by more than ``--tol``); that is what ``tests/cli/peer_ross.rs`` runs.

Usage: python benches/peer/ross_compare.py --bin target/release/geared_rotor_monitor
Needs: pip install -r benches/peer/requirements.txt
"""
import argparse
import contextlib
import io
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

E, RHO, NU = 2.1e11, 7800.0, 0.3
G = E / (2.0 * (1.0 + NU))
AXIAL_KZZ = 1.0e8

# A model: shafts (name, element count, element length m, outer diameter m), disks
# (shaft, node, m kg, Id, Ip kg m2), bearings (shaft, node, kxx, kyy, cxx, cyy, kzz),
# optional spur mesh, the speed of the modal solve and the Campbell range (rpm of
# the first shaft, the driving one).
MODELS = {
    "single": {
        "title": "single-shaft rotor",
        "shafts": [("s", 49, 1.5 / 49, 0.05)],
        "disks": [("s", 16, 20.0, 0.15, 0.28), ("s", 33, 15.0, 0.10, 0.18)],
        "bearings": [("s", 0, 1.0e7, 1.2e7, 0.0, 0.0, AXIAL_KZZ),
                     ("s", 49, 1.0e7, 1.2e7, 0.0, 0.0, 0.0)],
        "mesh": None,
        "speed_rpm": 3000.0,
        "campbell_rpm": (0.0, 6000.0),
    },
    "spur": {
        "title": "spur gear pair",
        "shafts": [("pinion", 24, 0.025, 0.05), ("wheel", 24, 0.030, 0.065)],
        "disks": [("pinion", 4, 5.0, 0.010, 0.018), ("wheel", 20, 12.0, 0.050, 0.090)],
        "bearings": [("pinion", 0, 5.0e7, 6.0e7, 2.0e3, 2.0e3, AXIAL_KZZ),
                     ("pinion", 24, 5.0e7, 6.0e7, 2.0e3, 2.0e3, 0.0),
                     ("wheel", 0, 8.0e7, 9.0e7, 3.0e3, 3.0e3, AXIAL_KZZ),
                     ("wheel", 24, 8.0e7, 9.0e7, 3.0e3, 3.0e3, 0.0)],
        # The gears are rigid bodies at the mesh nodes, given to both codes by their
        # inertias: (shaft, node, teeth, m, Id, Ip).
        "mesh": {
            "gears": [("pinion", 12, 30, 2.2, 0.0028, 0.0045),
                      ("wheel", 12, 60, 8.0, 0.017, 0.032)],
            "module_m": 0.003,
            "pressure_angle_deg": 20.0,
            "face_width_m": 0.03,
            "stiffness_n_per_m": 4.0e8,
        },
        "speed_rpm": 3000.0,
        "campbell_rpm": (0.0, 6000.0),
    },
}


def rpm_to_rad_s(rpm):
    return rpm * math.pi / 30.0


def import_ross():
    # ROSS pulls in ccp and CoolProp, which print a REFPROP notice on import (partly from C,
    # straight to file descriptor 1) and warn: keep both out of the output.
    sys.stdout.flush()
    saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import ross as rs
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
    return rs


def ross_model(spec):
    rs = import_ross()
    steel = rs.Material(name="steel_peer", rho=RHO, E=E, G_s=G)
    rotors = []
    for name, count, le, d in spec["shafts"]:
        shaft = [
            rs.ShaftElement(L=le, idl=0.0, odl=d, material=steel, shear_effects=True,
                            rotary_inertia=True, gyroscopic=True, shear_method_calc="cowper")
            for _ in range(count)
        ]
        disks = [rs.DiskElement(n=n, m=m, Id=i_d, Ip=i_p)
                 for s, n, m, i_d, i_p in spec["disks"] if s == name]
        mesh = spec["mesh"]
        if mesh:
            disks += [
                rs.GearElement(n=n, m=m, Id=i_d, Ip=i_p, n_teeth=z,
                               pitch_diameter=z * mesh["module_m"],
                               pr_angle=math.radians(mesh["pressure_angle_deg"]), helix_angle=0.0)
                for s, n, z, m, i_d, i_p in mesh["gears"] if s == name
            ]
        bearings = [rs.BearingElement(n=n, kxx=kx, kyy=ky, cxx=cx, cyy=cy, kzz=kz)
                    for s, n, kx, ky, cx, cy, kz in spec["bearings"] if s == name]
        rotors.append(rs.Rotor(shaft, disks, bearings))
    if len(rotors) == 1:
        return rotors[0]
    mesh = spec["mesh"]
    # Centre line along +x (orientation 0): ROSS's line of action is then
    # (sin α, cos α) in (x, y), ours with center_line_angle 0 and drive a_positive.
    return rs.MultiRotor(rotors[0], rotors[1],
                         coupled_nodes=(mesh["gears"][0][1], mesh["gears"][1][1]),
                         gear_mesh_stiffness=mesh["stiffness_n_per_m"], orientation_angle=0.0)


def our_yaml(spec):
    def coeffs(pairs):
        return "{ " + ", ".join(f"{k}: {v!r}" for k, v in pairs if v != 0.0) + " }"

    lines = [f"name: ROSS peer {spec['title']}", f"reference_shaft: {spec['shafts'][0][0]}",
             "materials:",
             f"  steel: {{ youngs_modulus_pa: {E!r}, shear_modulus_pa: {G!r}, density_kg_m3: {RHO!r} }}",
             "shafts:"]
    for name, count, le, d in spec["shafts"]:
        lines += [f"  - name: {name}", "    material: steel", "    elements:"]
        lines += [f"      - {{ length_mm: {1000.0 * le!r}, outer_diameter_mm: {1000.0 * d!r} }}"] * count
    disks = [(s, n, m, i_d, i_p) for s, n, m, i_d, i_p in spec["disks"]]
    if spec["mesh"]:
        disks += [(s, n, m, i_d, i_p) for s, n, _, m, i_d, i_p in spec["mesh"]["gears"]]
    lines.append("disks:")
    for k, (s, n, m, i_d, i_p) in enumerate(disks):
        lines.append(f"  - {{ name: d{k}, at: {{ shaft: {s}, node: {n} }}, mass_kg: {m!r}, "
                     f"diametral_inertia_kg_m2: {i_d!r}, polar_inertia_kg_m2: {i_p!r} }}")
    lines.append("bearings:")
    for k, (s, n, kx, ky, cx, cy, kz) in enumerate(spec["bearings"]):
        b = f"  - {{ name: b{k}, at: {{ shaft: {s}, node: {n} }}, "
        b += f"stiffness: {coeffs([('x_x', kx), ('y_y', ky), ('z_z', kz)])}"
        if cx or cy:
            b += f", damping: {coeffs([('x_x', cx), ('y_y', cy)])}"
        lines.append(b + " }")
    mesh = spec["mesh"]
    if mesh:
        (sa, na, za, *_), (sb, nb, zb, *_) = mesh["gears"]
        lines += [
            "gear_sets:",
            "  - name: A",
            "    type: spur",
            f"    gear_a: {{ shaft: {sa}, teeth: {za}, nodes: [{na}] }}",
            f"    gear_b: {{ shaft: {sb}, teeth: {zb}, nodes: [{nb}] }}",
            f"    normal_module_mm: {1000.0 * mesh['module_m']!r}",
            f"    normal_pressure_angle_deg: {mesh['pressure_angle_deg']!r}",
            "    helix_angle_deg: 0.0",
            f"    face_width_mm: {1000.0 * mesh['face_width_m']!r}",
            "    center_line_angle_deg: 0.0",
            "    drive: a_positive",
            f"    stiffness: {{ model: constant, stiffness_n_per_m: {mesh['stiffness_n_per_m']!r} }}",
        ]
    # No excitation orders: ROSS's run_campbell finds no critical speeds, so neither do we.
    lines += ["operating: { min_speed_rpm: 0, max_continuous_speed_rpm: 6000, trip_speed_rpm: 6600 }",
              "excitation: { mesh_harmonics: [], shaft_orders: [] }", ""]
    return "\n".join(lines)


def median_time(fn, runs):
    """Median wall and CPU (all threads of this process) seconds of `fn`, and its last result."""
    if runs > 1:
        fn()  # warm-up, untimed: first-call costs (imports, JIT, caches) are not the solve
    walls, cpus, out = [], [], None
    for _ in range(runs):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), out


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def match(ref, ours):
    """Relative difference of each reference frequency to its nearest unused one of ours."""
    free = list(ours)
    rels = []
    for r in sorted(ref):
        if not free:
            rels.append(math.inf)
            continue
        k = min(range(len(free)), key=lambda i: abs(free[i] - r))
        rels.append(abs(free.pop(k) - r) / abs(r))
    return rels


class Ours:
    def __init__(self, binary, model_path, threads):
        self.binary, self.model = binary, str(model_path)
        self.env = dict(os.environ)
        if threads:
            self.env["RAYON_NUM_THREADS"] = str(threads)

    def run(self, *args):
        cmd = [self.binary, *args[:1], "--model", self.model, *args[1:], "--format", "json", "--timing"]
        c0, t0 = children_cpu(), time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True, env=self.env)
        wall, cpu = time.perf_counter() - t0, children_cpu() - c0
        if r.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
        return wall, cpu, json.loads(r.stdout)


def time_ours(ours, runs, *args):
    if runs > 1:
        ours.run(*args)  # warm-up, untimed (page cache), as for ROSS
    walls, cpus, solves, out = [], [], [], None
    for _ in range(runs):
        wall, cpu, out = ours.run(*args)
        walls.append(wall)
        cpus.append(cpu)
        solves.append(out["timing"]["solve_ms"] * 1e-3)
    return statistics.median(walls), statistics.median(cpus), statistics.median(solves), out


def modal_task(rotor, ours, spec, modes, runs):
    omega = rpm_to_rad_s(spec["speed_rpm"])
    # ROSS caches run_modal per argument set: nudge the speed so that every call solves.
    # num_modes = 2 (modes + 2) as ROSS's own run_campbell asks for `modes` frequencies;
    # ROSS returns the lowest num_modes / 2 non-rigid ones.
    nudge = iter(range(1, 10**6))
    t_ross, c_ross, modal = median_time(
        lambda: rotor.run_modal(speed=omega * (1.0 + 1e-12 * next(nudge)), num_modes=2 * (modes + 2)), runs)
    ross_wd = np.asarray(modal.wd[:modes]) / (2 * math.pi)
    ross_wn = np.asarray(modal.wn[:modes]) / (2 * math.pi)
    # Ours: the lowest modes + 2, less the rigid-body ones (torsion of the train).
    t_proc, c_proc, t_solve, res = time_ours(ours, runs, "modal", "--speed-rpm", repr(spec["speed_rpm"]),
                                     "--modes", str(modes + 2), "--solver", "fast")
    flex = [m for m in res["modes"] if not m["rigid_body"]]
    ours_wd = [m["damped_frequency_hz"] for m in flex]
    ours_wn = [m["frequency_hz"] for m in flex]
    rel = max(match(ross_wd, ours_wd) + match(ross_wn, ours_wn))
    rows = list(zip(sorted(ross_wd), sorted(ours_wd[:modes])))
    return {"ross_s": t_ross, "proc_s": t_proc, "solve_s": t_solve, "rel": rel, "rows": rows,
            "ross_cpu_s": c_ross, "proc_cpu_s": c_proc,
            "dof": res["dof"], "detail": f"{modes} modes at {spec['speed_rpm']:.0f} rpm"}


def campbell_task(rotor, ours, spec, modes, steps, runs):
    lo, hi = spec["campbell_rpm"]
    rpm = np.linspace(lo, hi, steps)
    nudge = iter(range(1, 10**6))

    def ross():
        k = next(nudge)
        return rotor.run_campbell(rpm_to_rad_s(rpm) * (1.0 + 1e-12 * k) + 1e-9 * k, frequencies=modes)

    t_ross, c_ross, camp = median_time(ross, runs)
    ross_hz = np.asarray(camp.wd) / (2 * math.pi)  # (speeds, modes), MAC-tracked order
    # The same work as ROSS's run_campbell(frequencies=modes): the lowest modes + 2 at
    # each speed (ours counts the rigid-body ones), in a fixed generous band.
    t_proc, c_proc, t_solve, res = time_ours(ours, runs, "campbell", "--from-rpm", repr(lo), "--to-rpm", repr(hi),
                                     "--steps", str(steps), "--min-frequency-hz", "0",
                                     "--max-frequency-hz", "5000", "--modes", str(modes + 2))
    assert len(res["speeds_rpm"]) == steps
    rel = 0.0
    for k in range(steps):
        ours_k = [t["frequencies_hz"][k] for t in res["tracks"] if t["frequencies_hz"][k] is not None]
        rel = max(rel, max(match(ross_hz[k], ours_k)))
    return {"ross_s": t_ross, "proc_s": t_proc, "solve_s": t_solve, "rel": rel, "rows": None,
            "ross_cpu_s": c_ross, "proc_cpu_s": c_proc,
            "detail": f"{steps} speeds {lo:.0f}-{hi:.0f} rpm, {modes} modes each"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", required=True, help="path to the geared_rotor_monitor binary")
    ap.add_argument("--runs", type=int, default=7, help="repetitions of each modal solve")
    ap.add_argument("--campbell-runs", type=int, default=3, help="repetitions of each Campbell")
    ap.add_argument("--modes", type=int, default=12)
    ap.add_argument("--steps", type=int, default=21)
    ap.add_argument("--models", default="single,spur")
    ap.add_argument("--tol", type=float, default=1e-4, help="largest relative frequency difference")
    ap.add_argument("--threads", type=int, default=0,
                    help="limit both codes to this many threads (BLAS for ROSS, rayon for ours); 0: defaults")
    ap.add_argument("--check", action="store_true", help="agreement only: one run of each task")
    ap.add_argument("--verbose", action="store_true", help="print the modal frequency lists")
    args = ap.parse_args()
    if args.check:
        args.runs = args.campbell_runs = 1

    limit = contextlib.nullcontext()
    if args.threads:
        from threadpoolctl import threadpool_limits
        limit = threadpool_limits(limits=args.threads)

    results = []
    with tempfile.TemporaryDirectory() as tmp, limit:
        for name in args.models.split(","):
            spec = MODELS[name]
            path = Path(tmp) / f"{name}.yaml"
            path.write_text(our_yaml(spec))
            rotor = ross_model(spec)
            ours = Ours(args.bin, path, args.threads)
            m = modal_task(rotor, ours, spec, args.modes, args.runs)
            c = campbell_task(rotor, ours, spec, args.modes, args.steps, args.campbell_runs)
            results.append((spec, "modal", m))
            results.append((spec, "campbell", c))
            if args.verbose:
                print(f"{spec['title']}, {m['dof']} DOF, {m['detail']}: damped frequencies")
                print(f"{'mode':>4} {'ROSS Hz':>14} {'ours Hz':>14}")
                for k, (a, b) in enumerate(m["rows"]):
                    print(f"{k:>4} {a:>14.6f} {b:>14.6f}")

    runs = "--check: 1 run, no warm-up, times include first-call costs (not a benchmark)" if args.check else f"medians of {args.runs} (modal) / {args.campbell_runs} (Campbell) runs"
    threads = f"{args.threads} thread(s)" if args.threads else "default threads"
    print(f"ROSS vs geared_rotor_monitor, {runs}, {threads}; ratio = ROSS time / our time")
    head = (f"{'model':<18} {'task':<8} {'what':<35} | {'ROSS':>8} {'ours proc':>9} {'ours solve':>10} "
            f"{'ratio proc':>10} {'ratio solve':>11} | {'ROSS cpu':>8} {'ours cpu':>8} {'ratio cpu':>9} | {'max rel diff':>12}")
    print(head)
    print("-" * len(head))
    worst = 0.0
    for spec, task, r in results:
        worst = max(worst, r["rel"])
        print(f"{spec['title']:<18} {task:<8} {r['detail']:<35} | {1e3 * r['ross_s']:>8.1f} {1e3 * r['proc_s']:>9.1f} "
              f"{1e3 * r['solve_s']:>10.1f} {r['ross_s'] / r['proc_s']:>9.1f}x {r['ross_s'] / r['solve_s']:>10.1f}x | "
              f"{1e3 * r['ross_cpu_s']:>8.1f} {1e3 * r['proc_cpu_s']:>8.1f} {r['ross_cpu_s'] / r['proc_cpu_s']:>8.1f}x | "
              f"{r['rel']:>12.2e}")
    print("times in ms: wall clock, except the cpu columns (CPU time of all threads: ROSS's process during the call, "
          "our whole child process); ours proc = the whole CLI command, ours solve = its --timing solve_ms")
    ok = worst <= args.tol
    print(f"agreement: largest relative frequency difference {worst:.2e} "
          f"({'within' if ok else 'OUTSIDE'} {args.tol:.0e})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
