"""A parameter study in a few lines: the rig's lowest flexible modes and its first
critical speed against the stiffness of the input shaft's bearings, plotted with
matplotlib when it is installed.

    python python/examples/bearing_sweep.py [--plot sweep.png]

Run from the repository root (the bundled model's path is relative to it).
"""

import argparse

import numpy as np

import geared_rotor_monitor as grm

BEARINGS = ("bearings[0]", "bearings[1]")  # the input shaft's two bearings


def sweep(model: grm.Model, stiffnesses_n_per_m: np.ndarray, speed_rpm: float = 3000.0, modes: int = 10,
          quantity: str = "damped_frequency_hz"):
    """`quantity` (Hz) of the lowest `modes` flexible modes at `speed_rpm`, one row per
    bearing stiffness (direct x_x = y_y of both bearings), in the solver's order."""
    rows = []
    for k in stiffnesses_n_per_m:
        changed = model.with_changes({f"{b}.stiffness.{d}": float(k) for b in BEARINGS for d in ("x_x", "y_y")})
        result = changed.modal(speed_rpm, modes=modes + 2)
        flexible = [m[quantity] for m in result.modes if not m.rigid_body][:modes]
        rows.append(flexible)
    return np.array(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default="config/double_helical_rig.yaml")
    ap.add_argument("--plot", help="write the figure here (needs matplotlib)")
    args = ap.parse_args()
    model = grm.Model.from_file(args.model)
    k = np.geomspace(2e7, 2e9, 13)
    hz = sweep(model, k)
    print(f"{'k N/m':>10} " + " ".join(f"{'mode ' + str(j):>9}" for j in range(hz.shape[1])))
    for kk, row in zip(k, hz):
        print(f"{kk:>10.3g} " + " ".join(f"{f:>9.2f}" for f in row))
    if args.plot:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib is not installed: no figure")
            return
        fig, ax = plt.subplots(figsize=(7, 4.5))
        ax.semilogx(k, hz, marker=".")
        ax.set_xlabel("input bearing stiffness x_x = y_y, N/m")
        ax.set_ylabel("damped natural frequency, Hz")
        ax.set_title(f"{model.name}: lowest flexible modes at 3000 rpm")
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        fig.savefig(args.plot)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
