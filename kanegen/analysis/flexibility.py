"""Dynamic flexibility (receptance) of elastic-rod models, and the seed's formulas (seed 001).

* :func:`receptance` -- Y(Omega) = u / F between sections of a compiled rod model, from the
  generated linear matrices: (K - Omega^2 M + i Omega C)^-1 (one complex solve per frequency).
  Displacements and forces are taken along the rod's own axes (axial or transverse);
  :func:`receptance_matrix` gives the 2 x 2 in-plane matrix at once.
* Closed forms of a uniform rod for checks: :func:`fixed_free_receptance` (u(l)/F at the tip,
  optionally spinning: centrifugal stretch only) and :func:`free_free_receptances`
  (Ya, Yb, Yc, Yd of the seed's Pasek formula).
* :func:`seed_partial_flexibility` -- the seed's Galerkin partial flexibility of one rotating,
  damped rod in its in-plane model (the structure of its Eq. 37, whose print is garbled; the
  denominator is the 2x2 determinant derived from its Eqs. 19-20).
* :func:`pasek_substitute` (the seed's Eq. 36 as printed) and :func:`substitute_flexibility`
  (the same coupling as receptance algebra, also for 2x2 in-plane receptance matrices).

Units: frequencies in Hz at the interface (Omega = 2 pi f inside), Y in m/N.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError, did_you_mean
from .ports import point_jacobian
from .response import FrequencyResponse, plot_frf, receptance_vector

AXES = ("axial", "transverse")


def _check_rod(model, rod):
    if rod not in model.rods:
        raise InputError(f"model '{model.name}' has no rod '{rod}'"
                         f"{did_you_mean(rod, list(model.rods))}")


def check_time_invariant(model, p=None, q0=None):
    """Raise if the small-oscillation matrices change with time: rods that turn relative to
    each other make the linear equations periodic, and a receptance does not exist."""
    n = model.n
    q = np.zeros(n) if q0 is None else q0
    times = (0.0, 0.137, 0.711)
    M = [model.mass_matrix(q, p, t) for t in times]
    scale = np.max(np.abs(M[0]))
    if any(np.max(np.abs(Mt - M[0])) > 1e-10 * scale for Mt in M[1:]):
        raise InputError(f"model '{model.name}': the rods turn relative to each other (a rod on "
                         "a rod with a non-zero relative rate), so the small-oscillation "
                         "equations are periodic in time and have no receptance; set the "
                         "relative rates to 0 (rod 1 may spin) or simulate in time")


def section_rows(model, rod, x, lin, p=None, t=0.0):
    """d(section displacement)/dq at section x (m) of a rod about the linearisation point,
    in the rod's axes: (axial row, transverse row), each an n-vector. Includes the motion of
    the rod's base (the parents' deformation), so it is the section's total elastic
    displacement."""
    _check_rod(model, rod)
    J = point_jacobian(model, rod, [float(x), 0.0, 0.0], lin.q0, p, t)
    R = model.body_states(lin.q0, t=t, p=p)["rotation"][model.bodies.index(rod)]
    return R[:, 0] @ J, R[:, 1] @ J


def receptance(model, freqs_hz, response, excitation=None, response_axis="axial",
               excitation_axis="axial", lin=None, p=None) -> FrequencyResponse:
    """Y(f) = u / F (m/N) of a rod model.

    response: (rod, x) -- the section whose displacement along ``response_axis`` is read.
    excitation: (rod, x) -- a unit force along ``excitation_axis`` of that rod at section x;
    or the name of a model input (a load), or None for the model's first input.
    """
    for ax in (response_axis, excitation_axis):
        if ax not in AXES:
            raise InputError(f"axis must be 'axial' or 'transverse', got {ax!r}")
    lin = lin or model.linearize(p=p)
    check_time_invariant(model, p, lin.q0)
    c = section_rows(model, response[0], response[1], lin, p)[AXES.index(response_axis)]
    if excitation is None or isinstance(excitation, str):
        name = excitation or (model.inputs[0] if model.inputs else None)
        if name not in lin.inputs:
            raise InputError(f"model '{model.name}' has no input {name!r}"
                             f"{did_you_mean(str(name), lin.inputs)}")
        b = lin.B[:, lin.inputs.index(name)]
        in_label = name
    else:
        b = section_rows(model, excitation[0], excitation[1], lin, p)[
            AXES.index(excitation_axis)]
        in_label = f"force:{excitation[0]}@{excitation[1]:g}:{excitation_axis}"
    f = np.asarray(freqs_hz, dtype=float)
    H = receptance_vector(lin, f, b) @ c
    return FrequencyResponse(f, H, in_label, f"{response[0]}@{response[1]:g}.{response_axis}",
                             "N", "m", {"model": model.name})


def receptance_matrix(model, freqs_hz, response, excitation, lin=None, p=None) -> np.ndarray:
    """In-plane receptance matrix Y[f, i, j] (m/N, nf x 2 x 2): displacement along axis i
    (axial, transverse) of section ``response`` = (rod, x) per unit force along axis j of rod
    section ``excitation`` = (rod, x), both in their rods' axes. One linearisation and one
    complex solve per frequency serve all four entries."""
    lin = lin or model.linearize(p=p)
    check_time_invariant(model, p, lin.q0)
    c = np.array(section_rows(model, response[0], response[1], lin, p))      # 2 x n
    b = np.array(section_rows(model, excitation[0], excitation[1], lin, p))  # 2 x n
    out = np.empty((len(freqs_hz), 2, 2), dtype=complex)
    for j in range(2):
        out[:, :, j] = receptance_vector(lin, np.asarray(freqs_hz, dtype=float), b[j]) @ c.T
    return out


# ----------------------------------------------------------------------------------------
# closed forms of a uniform rod (continuum), for checks
# ----------------------------------------------------------------------------------------
def _k(freqs_hz, young, density, spin=0.0):
    """Wavenumber (1/m): k^2 = (Omega^2 + spin^2) / a^2 -- the centrifugal term -rho A W^2 u
    acts as a negative axial spring per unit length."""
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    return np.sqrt(w ** 2 + spin ** 2) / np.sqrt(young / density)


def fixed_free_receptance(freqs_hz, young, area, density, length, spin=0.0):
    """Tip receptance u(l)/F (m/N) of a rod fixed at x = 0, axial force at x = l:
    tan(k l) / (E A k); static limit l / (E A). ``spin`` (rad/s): the rod turns about its
    fixed end (centrifugal stretch, axial field only)."""
    k = _k(freqs_hz, young, density, spin)
    return np.tan(k * length) / (young * area * k)


def free_free_receptances(freqs_hz, young, area, density, length, spin=0.0):
    """(Ya, Yb, Yc, Yd) of a free-free rod in the seed's notation: Ya load and response at
    x = 0, Yb at x = l, Yc load at l / response at 0, Yd load at 0 / response at l:
    Ya = Yb = -cot(k l)/(E A k), Yc = Yd = -1/(E A k sin(k l))."""
    k = _k(freqs_hz, young, density, spin)
    ea = young * area
    ya = -1.0 / (np.tan(k * length) * ea * k)
    yc = -1.0 / (np.sin(k * length) * ea * k)
    return ya, ya.copy(), yc, yc.copy()


def pasek_substitute(Ya2, Yb2, Yc2, Yd2, Yb1):
    """The seed's Eq. 36 as printed (Pasek): substitute flexibility at the free end of rod 2
    attached to the tip of rod 1, Yz = (Ya2 Yb2 + Yb1 Yb2 - Yc2 Yd2) / (Yb1 + Ya2)."""
    return (Ya2 * Yb2 + Yb1 * Yb2 - Yc2 * Yd2) / (Yb1 + Ya2)


def substitute_flexibility(Ya2, Yb2, Yc2, Yd2, Yb1):
    """Receptance coupling of rod 2 on the tip of rod 1: Yz = Yb2 - Yc2 (Ya2 + Yb1)^-1 Yd2.
    Scalars (per frequency) or arrays of 2x2 in-plane receptance matrices (nf x 2 x 2, rod
    axes). For scalars it is :func:`pasek_substitute` rearranged."""
    Ya2, Yb2, Yc2, Yd2, Yb1 = (np.asarray(v) for v in (Ya2, Yb2, Yc2, Yd2, Yb1))
    if Ya2.ndim >= 2 and Ya2.shape[-2:] == (2, 2):
        return Yb2 - Yc2 @ np.linalg.solve(Ya2 + Yb1, Yd2)
    return Yb2 - Yc2 * Yd2 / (Ya2 + Yb1)


def seed_partial_flexibility(freqs_hz, x_response, x_load, length, young, area, density,
                             spin=0.0, beta=0.0, modes=40, family="cosine_free"):
    """The seed's Galerkin flexibility of one rod in its in-plane rotating model (Eqs. 17-22,
    orthogonalised as in Eqs. 34-35; the structure of Eq. 37): axial displacement at
    x_response per unit axial force at x_load (m/N),

        Y = sum_eta phi(x_r) phi(x_f) / (rho A int phi^2) * D / (D^2 + c^2),
        D = a^2 kappa^2 - W^2 - Omega^2 + i beta Omega,   c = 2 i W Omega + beta W,

    D^2 + c^2 being the determinant of the coupled X-Y pair (the seed's Dr + i Di). family
    'cosine_free' (cos(eta pi x/l), the seed's rods 2..n; int phi^2 = l for eta = 0, where the
    seed prints l/2) or 'sine' (sin((2 eta+1) pi x/(2l)), its first rod).
    """
    from ..derive.modes import ModeFamily
    fam = ModeFamily(family, tuple(range(modes)))
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    a2 = young / density
    kappa = np.array([(2 * i + 1) * np.pi / 2 if family == "sine" else i * np.pi
                      for i in fam.indices]) / length
    norm = np.array([float(fam.N[i][i]) for i in range(fam.n)]) * length
    wr = fam.values(x_response / length)[:, 0] * fam.values(x_load / length)[:, 0]
    D = a2 * kappa[None, :] ** 2 - spin ** 2 - w[:, None] ** 2 + 1j * beta * w[:, None]
    c = 2j * spin * w[:, None] + beta * spin
    return np.sum(wr / (density * area * norm) * D / (D ** 2 + c ** 2), axis=1)


def plot_flexibility(responses, path=None, title=None, labels=None):
    """|Y| (log scale) and phase of receptances; saves a PNG when ``path`` is given."""
    return plot_frf(responses, path, title=title, labels=labels, log_magnitude=True)
