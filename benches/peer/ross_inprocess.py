#!/usr/bin/env python3
"""ROSS and geared_rotor_monitor in one Python process: the same models, frequencies
compared, and the wall times of the same calls side by side.

The models and the ROSS side are those of ``ross_compare.py`` beside this file (a
single-shaft rotor of 300 DOF and a spur gear pair of 300 DOF; see its header for what
is matched). Ours is the Python binding (``pip install ./python``): the model parsed
once from the same YAML (as the ROSS rotor object is built once), then per call

* modal: ``model.modal(speed_rpm, modes=12 + 2)`` — the lowest modes, assembly
  included, as ROSS's ``run_modal`` assembles inside the call;
* Campbell: ``model.campbell(lo, hi, 21, modes=12 + 2, min_frequency_hz=0,
  max_frequency_hz=5000)`` — 21 speeds, MAC tracking, no orders (as ROSS's
  ``run_campbell`` computes no critical speeds).

Times are medians of ``--runs`` calls after one untimed warm-up call per task, wall
clock, both codes with their default threads, or ``--threads N`` for both (BLAS for
ROSS through threadpoolctl, rayon for ours through RAYON_NUM_THREADS, set before the
first call builds the pool); one thread each is the comparison a busy machine
disturbs least. ``--check`` runs each task once and
checks only the agreement (exit 1 when a frequency differs by more than ``--tol``).

Usage: python benches/peer/ross_inprocess.py [--runs 7] [--check]
Needs: benches/peer/requirements.txt and the binding, in one venv.
"""
import argparse
import contextlib
import math
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ross_compare import MODELS, match, median_time, our_yaml, ross_model, rpm_to_rad_s  # noqa: E402

import geared_rotor_monitor as grm  # noqa: E402


def modal_task(rotor, ours, spec, modes, runs):
    omega = rpm_to_rad_s(spec["speed_rpm"])
    nudge = iter(range(1, 10**6))  # ROSS caches run_modal per argument set
    t_ross, c_ross, modal = median_time(
        lambda: rotor.run_modal(speed=omega * (1.0 + 1e-12 * next(nudge)), num_modes=2 * (modes + 2)), runs)
    ross_wd = np.asarray(modal.wd[:modes]) / (2 * math.pi)
    t_ours, c_ours, res = median_time(lambda: ours.modal(spec["speed_rpm"], modes=modes + 2), runs)
    flex = [m for m in res.modes if not m.rigid_body]
    rel = max(match(ross_wd, [m.damped_frequency_hz for m in flex]))
    return t_ross, t_ours, c_ross, c_ours, rel, f"{modes} modes at {spec['speed_rpm']:.0f} rpm"


def campbell_task(rotor, ours, spec, modes, steps, runs):
    lo, hi = spec["campbell_rpm"]
    rpm = np.linspace(lo, hi, steps)
    nudge = iter(range(1, 10**6))

    def ross():
        k = next(nudge)
        return rotor.run_campbell(rpm_to_rad_s(rpm) * (1.0 + 1e-12 * k) + 1e-9 * k, frequencies=modes)

    t_ross, c_ross, camp = median_time(ross, runs)
    ross_hz = np.asarray(camp.wd) / (2 * math.pi)
    t_ours, c_ours, res = median_time(
        lambda: ours.campbell(lo, hi, steps, modes=modes + 2, min_frequency_hz=0.0, max_frequency_hz=5000.0),
        runs)
    assert len(res.speeds_rpm) == steps
    rel = 0.0
    for k in range(steps):
        ours_k = [t.frequencies_hz[k] for t in res.tracks if not math.isnan(t.frequencies_hz[k])]
        rel = max(rel, max(match(ross_hz[k], ours_k)))
    return t_ross, t_ours, c_ross, c_ours, rel, f"{steps} speeds {lo:.0f}-{hi:.0f} rpm, {modes} modes"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--modes", type=int, default=12)
    ap.add_argument("--steps", type=int, default=21)
    ap.add_argument("--models", default="single,spur")
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--check", action="store_true", help="agreement only: one run of each task")
    ap.add_argument("--threads", type=int, default=0, help="threads of both codes; 0: their defaults")
    args = ap.parse_args()
    runs = 1 if args.check else args.runs
    limit = contextlib.nullcontext()
    if args.threads:
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)  # read when rayon's pool starts
        from threadpoolctl import threadpool_limits
        limit = threadpool_limits(limits=args.threads)
    with limit:
        rows = measure(args, runs)
    how = "--check: 1 run, no warm-up (not a benchmark)" if args.check else f"medians of {runs} runs after a warm-up"
    threads = f"{args.threads} thread(s) each" if args.threads else "default threads"
    print(f"ROSS vs geared_rotor_monitor in one Python process, {how}, {threads}, our binding built with "
          f"the {grm._native.__build_profile__} profile; ratio = ROSS time / our time")
    return report(rows, args.tol)


def measure(args, runs):
    rows = []
    for name in args.models.split(","):
        spec = MODELS[name]
        rotor = ross_model(spec)
        ours = grm.Model.from_yaml(our_yaml(spec), source=f"{name}.yaml")
        rows.append((spec["title"], "modal", ours.dof_count, *modal_task(rotor, ours, spec, args.modes, runs)))
        rows.append((spec["title"], "campbell", ours.dof_count,
                     *campbell_task(rotor, ours, spec, args.modes, args.steps, runs)))
    return rows


def report(rows, tol):
    head = (f"{'model':<18} {'task':<8} {'DOF':>4} {'what':<32} | {'ROSS ms':>9} {'ours ms':>9} {'ratio':>8} | "
            f"{'ROSS cpu':>9} {'ours cpu':>9} {'ratio':>8} | {'max rel diff':>12}")
    print(head)
    print("-" * len(head))
    worst = 0.0
    for title, task, dof, t_ross, t_ours, c_ross, c_ours, rel, what in rows:
        worst = max(worst, rel)
        print(f"{title:<18} {task:<8} {dof:>4} {what:<32} | {1e3 * t_ross:>9.1f} {1e3 * t_ours:>9.1f} "
              f"{t_ross / t_ours:>7.1f}x | {1e3 * c_ross:>9.1f} {1e3 * c_ours:>9.1f} {c_ross / c_ours:>7.1f}x | "
              f"{rel:>12.2e}")
    print("ms: wall clock, then CPU time of all this process's threads during the call (the cpu "
          "ratio is the one another job on the machine disturbs least)")
    ok = worst <= tol
    print(f"agreement: largest relative frequency difference {worst:.2e} "
          f"({'within' if ok else 'OUTSIDE'} {tol:.0e})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
