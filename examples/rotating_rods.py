"""Dynamic flexibility of rotating rod chains (seed 001, Figs. 5 and 6).

Fig. 5: |Y| at the free end of a two-rod chain without rotation -- kanegen's assembled chain
(seed families and polynomial modes), the seed's Pasek formula from the partial
flexibilities of the two rods, and the closed form tan(k l)/(E A k).
Fig. 6: the same chain rotating (omega1 = 150 rad/s) with damping (beta = 20 1/s): each
longitudinal resonance splits into a kappa -/+ W (Coriolis coupling of the in-plane components).
The seed prints no parameters for its figures; the bundled rod_chain2 uses polymer rods.

    python3 examples/rotating_rods.py [--out docs]
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import kanegen  # noqa: E402
from kanegen.analysis import flexibility as fx  # noqa: E402
from kanegen.model import to_toml  # noqa: E402
from kanegen.models.rods import rod_chain  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs", help="folder for the PNGs")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    f = np.linspace(5.0, 1500.0, 1000)
    E, rho, A = 3.0e9, 1200.0, 1.0e-4
    chain = kanegen.load("rod_chain2")            # seed families, 6 modes per field and rod
    p_still = {"omega1": 0.0, "beta": 0.0}
    Y_seed = fx.receptance(chain, f, ("rod2", 0.8), "F", p=p_still).response
    build = Path("out/rotating_rods")
    build.mkdir(parents=True, exist_ok=True)
    poly_file = build / "rod_chain2_poly.toml"
    poly_file.write_text(to_toml(rod_chain(2, modes=8, fields="axial", shape="polynomial",
                                           name="rod_chain2_poly").to_dict()))
    poly = kanegen.load(poly_file)
    Y_poly = fx.receptance(poly, f, ("rod2", 0.8), "F", p=p_still).response
    ya, yb, yc, yd = fx.free_free_receptances(f, E, A, rho, 0.8)
    Y_pasek = fx.pasek_substitute(ya, yb, yc, yd, fx.fixed_free_receptance(f, E, A, rho, 1.0))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogy(f, np.abs(Y_pasek), color="0.6", lw=4, label="Pasek (Eq. 36), closed-form partial flexibilities")
    ax.semilogy(f, np.abs(Y_poly), "C0", lw=1.5, label="kanegen chain, polynomial modes (8 per rod)")
    ax.semilogy(f, np.abs(Y_seed), "C3--", lw=1.2, label="kanegen chain, seed's modes (6 per field)")
    ax.set(xlabel="excitation frequency (Hz)", ylabel="|Y| at the free end (m/N)",
           title="Fig. 5: two-rod system without rotation")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rods_fig5.png", dpi=120)
    plt.close(fig)

    p_rot = {"omega1": 150.0, "beta": 20.0}
    Y_rot = fx.receptance(chain, f, ("rod2", 0.8), "F", p=p_rot).response
    Y_damped = fx.receptance(chain, f, ("rod2", 0.8), "F", p={"omega1": 0.0, "beta": 20.0}).response
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogy(f, np.abs(Y_damped), color="0.6", lw=1.5, label="not rotating, beta = 20 1/s")
    ax.semilogy(f, np.abs(Y_rot), "C3", lw=1.5, label="rotating at 150 rad/s, beta = 20 1/s")
    ax.set(xlabel="excitation frequency (Hz)", ylabel="|Y| at the free end (m/N)",
           title="Fig. 6: two-rod system rotating, with damping\n(each resonance splits by "
                 "+/- W / 2 pi = 23.9 Hz)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rods_fig6.png", dpi=120)
    plt.close(fig)
    peaks = [round(fr, 1) for fr, _ in fx.FrequencyResponse(f, Y_rot, "F", "tip").peaks(4)]
    print(f"wrote {out / 'rods_fig5.png'} and {out / 'rods_fig6.png'}; rotating peaks (Hz): "
          f"{sorted(peaks)}")


if __name__ == "__main__":
    main()
