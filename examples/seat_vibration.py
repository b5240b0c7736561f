"""The 13-segment, 78-DOF seated human (seed 002) on a seat vibrating vertically at 1 g.

Simulates the full nonlinear model from its static equilibrium under gravity, then plots the
seat and head vertical accelerations and the vertical motion of the trunk segments.

    python3 examples/seat_vibration.py [--frequency 4.85] [--out out/seat_vibration.png]
"""
import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import kanegen  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frequency", type=float, default=4.85, help="seat frequency (Hz)")
    ap.add_argument("--duration", type=float, default=4.0, help="simulated time (s)")
    ap.add_argument("--out", default="out/seat_vibration.png", help="PNG to write")
    args = ap.parse_args()

    model = kanegen.load("human13")
    params = {"seat_frequency": args.frequency}
    t = np.linspace(0.0, args.duration, int(400 * args.duration) + 1)
    t0 = time.perf_counter()
    res = kanegen.simulate(model, (0.0, args.duration), params=params, t_eval=t)
    elapsed = time.perf_counter() - t0

    # absolute vertical accelerations: seat (the input) and head mass centre
    p = model.param_vector(params)
    seat = np.array([model.input_vector(tk, p)[1] for tk in t])
    head = np.empty_like(t)
    head_cg = [0.006, 0.0, 0.028]
    for k, (tk, q, u) in enumerate(zip(t, res.q, res.u, strict=False)):
        qdd = model.rhs(tk, np.concatenate([q, u]), p)[model.n:]
        head[k] = model.body_point("head", head_cg, q, u, qdd, tk, p)["acceleration"][2]
    steady = t >= args.duration / 2
    ratio = np.sqrt(np.mean(head[steady] ** 2) / np.mean(seat[steady] ** 2))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    ax1.plot(t, seat / 9.81, label="seat (input)", color="0.4")
    ax1.plot(t, head / 9.81, label="head mass centre", color="C3")
    ax1.set_ylabel("vertical acceleration (g)")
    ax1.set_title(f"human13 (78 DOF) on a {args.frequency:g} Hz, 1 g seat: "
                  f"head/seat RMS ratio {ratio:.2f} (second half)")
    ax1.legend(loc="upper right")
    ax1.grid(alpha=0.3)
    for name in ("lower_torso", "center_torso", "upper_torso", "neck", "head"):
        ax2.plot(t, 1000 * res[f"{name}_tz"], label=name.replace("_", " "))
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("joint vertical deflection (mm)")
    ax2.legend(ncol=3, fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    print(f"simulated {model.n} DOF for {args.duration:g} s in {elapsed:.2f} s; "
          f"head/seat RMS acceleration ratio {ratio:.2f}; wrote {out}")


if __name__ == "__main__":
    main()
