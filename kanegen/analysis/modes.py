"""Modes of the small-oscillation model M x'' + C x' + K x = B w: undamped natural frequencies (Hz)
and mass-normalised shapes, damped poles, and a plot of the shapes."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..linear import LinearModel
from .ports import AXIS


# ----------------------------------------------------------------------------------------
# modes
# ----------------------------------------------------------------------------------------
@dataclass
class Modes:
    """Modal data, ascending natural frequency.

    frequencies_hz: undamped natural frequencies |lambda| / 2 pi (Hz); damping_ratios: zeta;
    damped_frequencies_hz: Im(lambda) / 2 pi; shapes: n x m (complex when damping is not
    proportional, each normalised to a largest component of 1); proportional: whether C is
    classical (modes real).
    """
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    damped_frequencies_hz: np.ndarray
    shapes: np.ndarray
    coordinates: list
    proportional: bool
    undamped_frequencies_hz: np.ndarray = None
    undamped_shapes: np.ndarray = None

    @property
    def oscillatory(self) -> np.ndarray:
        """True for underdamped (oscillating) modes; overdamped ones appear as real roots."""
        return self.damped_frequencies_hz > 1e-9 * np.maximum(self.frequencies_hz, 1.0)

    def table(self, count=None) -> list:
        m = len(self.frequencies_hz) if count is None else min(count, len(self.frequencies_hz))
        rows = []
        for k in range(m):
            shape = self.shapes[:, k]
            dom = int(np.argmax(np.abs(shape)))
            rows.append({"mode": k + 1, "frequency_hz": float(self.frequencies_hz[k]),
                         "damping_ratio": float(self.damping_ratios[k]),
                         "damped_frequency_hz": float(self.damped_frequencies_hz[k]),
                         "dominant_coordinate": self.coordinates[dom]})
        return rows


def _is_proportional(lin: LinearModel, tol=1e-9) -> bool:
    Minv = np.linalg.inv(lin.M)
    a = lin.C @ Minv @ lin.K
    b = lin.K @ Minv @ lin.C
    scale = max(np.abs(a).max(), np.abs(b).max(), 1e-300)
    return bool(np.abs(a - b).max() <= tol * scale)


def modes(lin: LinearModel, rigid_tol_hz=1e-6) -> Modes:
    """Natural frequencies, damping ratios and mode shapes of a linear model.

    Undamped modes from K phi = w^2 M phi (symmetric); damped (complex) modes from the state
    matrix. Rigid-body modes (0 Hz) are kept with zero damping.
    """
    f_u, phi_u = lin.undamped_modes()
    n = lin.n
    if not np.any(lin.C):
        zeta = np.zeros(n)
        return Modes(f_u, zeta, f_u.copy(), _normalise(phi_u), lin.coordinates, True, f_u, phi_u)
    # modes with zeta > 1 have two real roots; both are listed (as in a state-space eig)
    A, _ = lin.state_matrices()
    lam, vec = sla.eig(A)
    wn = np.abs(lam)
    # one entry per mode: keep Im >= 0; overdamped pairs appear as two real roots
    keep = lam.imag >= -1e-12 * np.maximum(wn, 1.0)
    lam, vec, wn = lam[keep], vec[:n, keep], wn[keep]
    order = np.lexsort((np.abs(lam.imag), wn))
    lam, vec, wn = lam[order], vec[:, order], wn[order]
    zeta = np.where(wn > 2 * np.pi * rigid_tol_hz, -lam.real / np.where(wn > 0, wn, 1), 0.0)
    prop = _is_proportional(lin)
    shapes = _normalise(vec)
    if prop:
        shapes = _normalise(np.real(shapes * np.exp(-1j * np.angle(shapes[np.argmax(
            np.abs(shapes), axis=0), np.arange(shapes.shape[1])]))))
    return Modes(wn / (2 * np.pi), zeta, np.abs(lam.imag) / (2 * np.pi), shapes, lin.coordinates,
                 prop, f_u, phi_u)


def _normalise(shapes):
    idx = np.argmax(np.abs(shapes), axis=0)
    ref = shapes[idx, np.arange(shapes.shape[1])]
    ref = np.where(ref == 0, 1, ref)
    return shapes / ref


def plot_mode_shapes(model, lin: LinearModel, mode_data: Modes, path=None, count=4, p=None,
                     plane=("x", "z"), scale=None, title=None):
    """Mode shapes drawn on the body tree: body origins joined parent to child, at equilibrium
    (grey) and displaced by each mode (real part), in a plane of the ground axes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = model.n
    count = min(count, len(mode_data.frequencies_hz))
    ia, ib = AXIS[plane[0]], AXIS[plane[1]]
    s0 = model.body_states(lin.q0, np.zeros(n), p=p)
    pos0 = s0["position"]
    parents = model.metadata["parents"]
    # each segment drawn from its origin through its mass centre to twice that distance
    from ..model.expressions import evaluate
    values = dict(zip(model.parameters, model.param_vector(p), strict=False))
    centres = np.array([[evaluate(c, values) for c in mc]
                        for mc in model.metadata["mass_centres"]])
    span = max(np.ptp(pos0[:, ia]), np.ptp(pos0[:, ib]), 1e-3)
    cols = min(count, 4)
    rows = int(np.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.4 * rows), squeeze=False)
    for k in range(count):
        ax = axes[k // cols][k % cols]
        shape = np.real(mode_data.shapes[:, k])
        amp = (scale or 0.15 * span) / max(np.abs(shape).max(), 1e-300)
        s1 = model.body_states(lin.q0 + amp * shape, np.zeros(n), p=p)
        for st, style in ((s0, dict(color="0.7", lw=1.5)), (s1, dict(color="C3", lw=2))):
            P, R = st["position"], st["rotation"]
            for i, par in enumerate(parents):
                if par in model.bodies:
                    j = model.bodies.index(par)
                    ax.plot([P[j, ia], P[i, ia]], [P[j, ib], P[i, ib]], **style)
                end = P[i] + 2 * R[i] @ centres[i]
                ax.plot([P[i, ia], end[ia]], [P[i, ib], end[ib]], **style)
            ax.plot(P[:, ia], P[:, ib], "o", ms=3, color=style["color"])
        ax.set_aspect("equal")
        ax.set_title(f"mode {k + 1}: {mode_data.frequencies_hz[k]:.2f} Hz, "
                     f"zeta {mode_data.damping_ratios[k]:.2f}", fontsize=8)
        ax.set_xlabel(f"{plane[0]} (m)", fontsize=8)
        ax.set_ylabel(f"{plane[1]} (m)", fontsize=8)
        ax.tick_params(labelsize=7)
    for k in range(count, rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle(title or f"{model.name}: mode shapes", fontsize=10)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
