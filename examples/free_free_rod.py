"""Finite-segment model of the free-free aluminium rod of seed 000 (Tables 2 and 3).

Builds plane finite-segment models of the rod with N = 5, 10, 20, 40 rigid segments (joint
springs EI/l, l = L/N), writes each to a TOML file, compiles it with ``kanegen.load``,
linearises it and compares its bending natural frequencies with the four columns of Table 3
and with the Euler-Bernoulli free-free values; fits the convergence rate (error ~ N^-p); shows
which reading of the rod's printed properties reproduces the table's analytical column;
checks the seed's scaling law (Eq. 14-16) against a model built directly at the larger size;
and updates EI to the experimental column (procedure step 5).

    python3 examples/free_free_rod.py [--out out/free_free_rod.png]
"""
import argparse
import json
import math
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

import kanegen  # noqa: E402
from kanegen.analysis.updating import update_parameters  # noqa: E402
from kanegen.model import to_toml  # noqa: E402
from kanegen.models.beams import (  # noqa: E402
    beam_frequencies,
    circular_section,
    finite_segment_beam,
    scale_beam_stiffness,
    similar_beam_parameters,
    similarity_frequency_factor,
)

SEGMENTS = (5, 10, 20, 40)
REFERENCE = Path("/work/shared/reference/seed_tables.json")
# Table 3 of seed 000 (Hz), used when the reference file is not there.
TABLE3 = {"analytical": [68.585, 189.05, 370.59, 612.66, 915.25],
          "finite_element": [71.59, 197.3, 386.6, 638.8, 954.0],
          "experimental": [84.375, 206.25, 396.875, 653.125, None],
          "finite_segment": [70.1, 191.05, 378.0, 636.5, 970.0]}
# Table 2 (US column): 0.0196 slug, 35 in, 0.5 in diameter, E = 10e6 lbf/in^2 = 6.89e10 Pa.
E_PA, DIAMETER, LENGTH, MASS_US = 6.89e10, 0.5 * 0.0254, 35 * 0.0254, 0.0196 * 14.5939


def table3():
    if REFERENCE.is_file():
        t = json.loads(REFERENCE.read_text())["free_free_rod"]["table3_printed"]
        return {"analytical": t["analytical_young_felgar_ref12"],
                "finite_element": t["finite_element_SAP_IV"],
                "experimental": t["experimental_modal_analysis"],
                "finite_segment": t["finite_segment_modeling"]}, str(REFERENCE)
    return TABLE3, "copy in this script"


def free_free_beta_l(count):
    """Roots of cosh(x) cos(x) = 1 (x > 0): the free-free Euler-Bernoulli beta_n L."""
    f = lambda x: np.cosh(x) * np.cos(x) - 1.0  # noqa: E731
    return np.array([brentq(f, (n + 0.5) * np.pi - 0.3, (n + 0.5) * np.pi + 0.3)
                     for n in range(1, count + 1)])


def euler_bernoulli_hz(bl, EI, mu, L):
    return bl ** 2 / (2 * np.pi * L ** 2) * np.sqrt(EI / mu)


def compile_rod(n, mu, EI, L, folder, name=None):
    """Build the rod model, write it as TOML, compile it with kanegen.load."""
    model = finite_segment_beam(n, L, mu, EI, ends="free-free", name=name or f"rod{n}")
    path = folder / f"{model.to_dict()['name']}.toml"
    path.write_text(to_toml(model.to_dict()))
    return kanegen.load(path)


def fmt(v, digits=2):
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/free_free_rod.png", help="PNG to write")
    args = ap.parse_args()
    out = Path(args.out)
    folder = out.parent / "free_free_rod"
    folder.mkdir(parents=True, exist_ok=True)

    tab, source = table3()
    analytical = np.array(tab["analytical"], dtype=float)
    bl = free_free_beta_l(5)

    # -- which reading of Table 2 reproduces the analytical column -------------------------
    I_area = math.pi * DIAMETER ** 4 / 64
    EI = E_PA * I_area                                   # 87.98 N m^2
    # sqrt(EI/mu) that fits the analytical column (least squares in log f)
    root_ei_mu = np.exp(np.mean(np.log(2 * np.pi * LENGTH ** 2 * analytical / bl ** 2)))
    mu_fit = EI / root_ei_mu ** 2
    area = math.pi * DIAMETER ** 2 / 4
    readings = [
        ("Table 2 US column: 0.0196 slug = 0.286 kg, 35 in", MASS_US / LENGTH),
        ("Table 2 SI column: 0.086 kg (misprint?)", 0.086 / LENGTH),
        ("nominal aluminium 2700 kg/m^3", 2700 * area),
        (f"EI/mu = {root_ei_mu ** 2:.1f} m^4/s^2 fitted to the analytical column", mu_fit),
    ]

    # -- the finite-segment models -----------------------------------------------------------
    models, freqs, rigid = {}, {}, {}
    for n in SEGMENTS:
        models[n] = compile_rod(n, mu_fit, EI, LENGTH, folder)
        lin = models[n].linearize(q0=np.zeros(models[n].n))
        fam = beam_frequencies(lin)
        f = np.full(5, np.nan)
        bend = fam["bending_xz"][:5]
        f[:bend.size] = bend
        freqs[n] = f
        rigid[n] = (fam["rigid"], fam["rigid_by_family"])
    exact = euler_bernoulli_hz(bl, EI, mu_fit, LENGTH)
    err = {n: freqs[n] / exact - 1.0 for n in SEGMENTS}

    print(f"# Free-free aluminium rod, seed 000 Table 3 (Table 3 from {source})\n")
    print(f"Rod: L = {LENGTH} m (35 in), solid d = {DIAMETER} m (0.5 in), E = {E_PA:.3g} Pa, "
          f"EI = {EI:.3f} N m^2, mu = {mu_fit:.4f} kg/m (mass {mu_fit * LENGTH:.4f} kg), "
          f"EI/mu = {EI / mu_fit:.2f} m^4/s^2.\n")
    print("| mode | Table 3 analytical | Table 3 FE | Table 3 experimental | Table 3 finite segment"
          " | Euler-Bernoulli (this rod) | " + " | ".join(f"N = {n}" for n in SEGMENTS)
          + f" | error N = {SEGMENTS[-1]} |")
    print("|---" * (7 + len(SEGMENTS)) + "|")
    for i in range(5):
        row = [str(i + 1), fmt(tab["analytical"][i], 3), fmt(tab["finite_element"][i], 2),
               fmt(tab["experimental"][i], 3), fmt(tab["finite_segment"][i], 2),
               fmt(exact[i], 3)] + [fmt(freqs[n][i], 3) for n in SEGMENTS]
        row.append(f"{100 * err[SEGMENTS[-1]][i]:+.5f} %")
        print("| " + " | ".join(row) + " |")
    print("\nFrequencies in Hz. A plane N-segment free-free model has N - 1 bending modes, so "
          "N = 5 has no fifth.")
    for n in SEGMENTS:
        r, by = rigid[n]
        print(f"- N = {n}: {len(r)} rigid-body modes at max {max(r):.1e} Hz "
              f"({by['bending_xz']} in bending: transverse translation and rotation; "
              f"{by['axial']} axial translation)")

    # -- convergence rate -------------------------------------------------------------------
    Ns = np.array(SEGMENTS, dtype=float)
    rates = []
    print("\n## Convergence (error = f_N / f_Euler-Bernoulli - 1)\n")
    print("| mode | " + " | ".join(f"N = {n}" for n in SEGMENTS) + " | p (N >= 10) | p (all N) |")
    print("|---" * (3 + len(SEGMENTS)) + "|")
    for i in range(5):
        e = np.array([err[n][i] for n in SEGMENTS])
        ok = np.isfinite(e)
        tail = ok & (Ns >= 10)
        p_tail = -np.polyfit(np.log(Ns[tail]), np.log(np.abs(e[tail])), 1)[0]
        p_all = -np.polyfit(np.log(Ns[ok]), np.log(np.abs(e[ok])), 1)[0]
        rates.append(p_tail)
        print(f"| {i + 1} | " + " | ".join(f"{v:+.3e}" if np.isfinite(v) else "—" for v in e)
              + f" | {p_tail:.2f} | {p_all:.2f} |")
    monotone = all(abs(err[a][i]) > abs(err[b][i]) for a, b in zip(SEGMENTS, SEGMENTS[1:], strict=False)
                   for i in range(5) if np.isfinite(err[a][i]))
    below = all(np.all(err[n][np.isfinite(err[n])] < 0) for n in SEGMENTS)
    print(f"\nObserved rate: error ~ N^-p with p = {np.mean(rates):.2f} (modes 1-5, "
          f"N = 10-40; range {min(rates):.2f}-{max(rates):.2f}); monotone in N: {monotone}; "
          f"every frequency below Euler-Bernoulli: {below}. First five within 1 % at N = "
          f"{SEGMENTS[-1]}: {bool(np.all(np.abs(err[SEGMENTS[-1]]) < 0.01))}.")
    paper_err = np.array(tab["finite_segment"]) / analytical - 1
    print("The paper's finite-segment column is " + ", ".join(f"{100 * v:+.1f}" for v in
          paper_err) + " % off its analytical column (its N is not printed); it errs above, "
          "these models below.")

    # -- readings ---------------------------------------------------------------------------
    n_big = SEGMENTS[-1]
    print(f"\n## Readings of Table 2 (EI = {EI:.2f} N m^2 from E and d; "
          f"finite-segment N = {n_big} at each mu, same compiled model)\n")
    print("| reading | mu (kg/m) | EB f1..f5 (Hz) | N = 40 f1..f5 (Hz) | rms dev. from Table 3 "
          "analytical |")
    print("|---|---|---|---|---|")
    for label, mu in readings:
        eb = euler_bernoulli_hz(bl, EI, mu, LENGTH)
        fs = beam_frequencies(models[n_big].linearize(q0=np.zeros(models[n_big].n),
                                                      p={"mu": mu}))["bending_xz"][:5]
        dev = 100 * np.sqrt(np.mean((fs / analytical - 1) ** 2))
        print(f"| {label} | {mu:.4f} | " + ", ".join(f"{v:.1f}" for v in eb) + " | "
              + ", ".join(f"{v:.1f}" for v in fs) + f" | {dev:.2f} % |")
    print(f"\nOnly EI/mu = {root_ei_mu ** 2:.1f} m^4/s^2 at L = 0.889 m reproduces the analytical "
          f"column (to {100 * np.max(np.abs(exact / analytical - 1)):.3f} %): with EI from the "
          f"printed E and d, mu = {mu_fit:.4f} kg/m, i.e. {mu_fit * LENGTH:.3f} kg and "
          f"{mu_fit / area:.0f} kg/m^3. The printed US mass 0.0196 slug (0.286 kg, the reading "
          f"consistent with a solid 0.5 in aluminium rod) gives f1 "
          f"{euler_bernoulli_hz(bl, EI, MASS_US / LENGTH, LENGTH)[0]:.1f} Hz, the SI 0.086 kg "
          f"{euler_bernoulli_hz(bl, EI, 0.086 / LENGTH, LENGTH)[0]:.1f} Hz.")

    # -- scaling law (seed Eq. 14-16) ---------------------------------------------------------
    C_l, C_r, n_s = 10.0, 4.0, 20
    small = models[n_s]
    lin_s = small.linearize(q0=np.zeros(small.n))
    xi = scale_beam_stiffness(1.0, C_l, C_r, n=1)
    # prediction: the small model's joint springs scaled by xi (Eq. 16), its segment masses by
    # C_r^2 C_l and inertias by C_r^2 C_l^3 (translation coordinates scale by C_l)
    is_angle = np.array([c.rsplit("_", 1)[1].startswith("r") for c in small.coordinates])
    D = np.where(is_angle, 1.0, 1.0 / C_l)   # coordinates of the small model per unit of large
    M_pred = C_r ** 2 * C_l ** 3 * (D[:, None] * lin_s.M * D[None, :])
    K_pred = xi * (D[:, None] * lin_s.K * D[None, :])
    from kanegen.linear import LinearModel
    pred = beam_frequencies(LinearModel(M_pred, lin_s.C, K_pred, lin_s.B, lin_s.q0,
                                        list(small.coordinates), []))["bending_xz"][:5]
    # direct: the large rod's own section (same material), written and compiled anew
    density = mu_fit / area
    big = circular_section(C_r * DIAMETER, E_PA, density)
    large = compile_rod(n_s, big["mass_per_length"], big["EI"], C_l * LENGTH, folder,
                        name=f"rod{n_s}_large")
    lin_l = large.linearize(q0=np.zeros(large.n))
    direct = beam_frequencies(lin_l)["bending_xz"][:5]
    similar = similar_beam_parameters(small.parameters, C_l, C_r)
    by_params = beam_frequencies(small.linearize(q0=np.zeros(small.n),
                                                 p=similar))["bending_xz"][:5]
    joint = [c for c in small.coordinates if c.endswith("_ry")][1]
    k_ratio = lin_l.K[small.coordinates.index(joint)][small.coordinates.index(joint)] / \
        lin_s.K[small.coordinates.index(joint)][small.coordinates.index(joint)]
    print(f"\n## Scaling law (Eq. 14-16): C_l = {C_l:g}, C_r = {C_r:g}, N = {n_s}\n")
    print(f"Joint bending spring EI/l: k_hat/k = {k_ratio:.6g} from the two models; "
          f"xi = C_r^4/C_l^n = {xi:.6g} with n = 1. Segment mass x C_r^2 C_l = "
          f"{C_r ** 2 * C_l:g}, segment inertia m l^2/12 x C_r^2 C_l^3 = {C_r ** 2 * C_l ** 3:g}, "
          f"so frequencies x C_r/C_l^2 = {similarity_frequency_factor(C_l, C_r):g}.\n")
    print("| mode | small rod (Hz) | predicted by scaling (Hz) | built at large size (Hz) | "
          "rel. difference |")
    print("|---|---|---|---|---|")
    for i in range(5):
        print(f"| {i + 1} | {freqs[n_s][i]:.4f} | {pred[i]:.6f} | {direct[i]:.6f} | "
              f"{pred[i] / direct[i] - 1:+.1e} |")
    print(f"\nMax relative difference predicted vs direct: "
          f"{np.max(np.abs(pred / direct - 1)):.1e}; small model evaluated at the similar "
          f"parameters vs direct: {np.max(np.abs(by_params / direct - 1)):.1e}.")

    # -- updating EI to the experimental column (procedure step 5) ------------------------------
    exp = np.array([v for v in tab["experimental"] if v is not None], dtype=float)
    res = update_parameters(models[n_big], exp, parameters=["EI"],
                            q0=np.zeros(models[n_big].n),
                            select_modes=lambda lin: beam_frequencies(lin)["bending_xz"])
    print(f"\n## Updating EI (mu fixed) to the experimental column, N = {n_big}\n")
    print(f"EI = {res.parameters['EI']:.2f} N m^2 (from {EI:.2f}; +-"
          f"{100 * res.relative_std['EI']:.1f} %), model " + ", ".join(
              f"{v:.1f}" for v in res.frequencies_hz) + " Hz vs measured " + ", ".join(
              f"{v:.1f}" for v in exp) + " Hz (residuals " + ", ".join(
              f"{100 * r:+.1f}" for r in res.residuals) + " %): one EI cannot fit the "
          "experimental ratios (mode 1 is +23 % off Euler-Bernoulli, modes 2-4 +7-9 %).")

    # -- figure ---------------------------------------------------------------------------------
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    grid = np.geomspace(5, 40, 50)
    for i in range(5):
        e = np.array([abs(err[n][i]) for n in SEGMENTS])
        ok = np.isfinite(e)
        line, = ax.loglog(Ns[ok], 100 * e[ok], "o-", label=f"mode {i + 1} (p = {rates[i]:.2f})")
        ax.axhline(100 * abs(paper_err[i]), color=line.get_color(), ls=":", lw=1)
    ref = 100 * abs(err[10][0]) * (grid / 10) ** -4
    ax.loglog(grid, ref, "k--", lw=1, label="slope N^-4")
    ax.set_xlabel("number of segments N")
    ax.set_ylabel("|f_N / f_Euler-Bernoulli - 1|  (%)")
    ax.set_title("Free-free rod (seed 000): finite-segment bending frequency error\n"
                 "dotted: the paper's finite-segment column vs its analytical column")
    ax.set_xticks(SEGMENTS)
    ax.set_xticklabels([str(n) for n in SEGMENTS])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
