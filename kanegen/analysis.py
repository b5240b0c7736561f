"""Stage 8: linear analysis — modes, frequency responses, responses to pulses, spectra.

Everything here works on the small-oscillation model ``M x'' + C x' + K x = B w`` that
:meth:`kanegen.runtime.CompiledModel.linearize` derives from the generated kernels. Frequencies
in Hz unless a name says rad/s; SI units otherwise.

Inputs of a frequency response: a model input channel (a load or ``ground_acceleration``), or
an ad-hoc unit force or torque at a body point (``force:BODY[@X,Y,Z]:AXIS``,
``torque:BODY:AXIS``). Outputs: a coordinate (``COORD``, ``COORD.velocity``,
``COORD.acceleration``) or a body point (``BODY[@X,Y,Z].displacement|velocity|acceleration.AXIS``;
displacement and velocity relative to the base, acceleration absolute, so a ground-acceleration
input to an acceleration output is the transmissibility).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .errors import InputError, did_you_mean
from .linear import LinearModel

AXIS = {"x": 0, "y": 1, "z": 2}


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


# ----------------------------------------------------------------------------------------
# input and output maps
# ----------------------------------------------------------------------------------------
_POINT = r"(?P<body>[A-Za-z_][A-Za-z0-9_]*)(?:@(?P<point>[-+0-9.eE]+,[-+0-9.eE]+,[-+0-9.eE]+))?"


def _unit_rate_jacobian(model, read, q0, p=None, t=0.0) -> np.ndarray:
    """d(read(states))/du at q0 (3 x n): ``read`` takes the kanegen body states or point
    velocity for given speeds; velocities are linear in u, so unit rates give exact columns
    (the value at u = 0, from prescribed motions, is subtracted)."""
    n = model.n
    J = np.empty((3, n))
    v0 = read(np.zeros(n))
    for j in range(n):
        u = np.zeros(n)
        u[j] = 1.0
        J[:, j] = read(u) - v0
    return J


def point_jacobian(model, body, point, q0, p=None, t=0.0) -> np.ndarray:
    """d(position of a body point)/dq at q0 (3 x n, ground axes): exact, from the point's
    velocity with unit coordinate rates (velocity is linear in u)."""
    return _unit_rate_jacobian(
        model, lambda u: model.body_point(body, point, q0, u, None, t, p)["velocity"], q0, p, t)


def _body_and_point(model, m, spec, role):
    body = m["body"]
    if body not in model.bodies:
        raise InputError(f"unknown body '{body}'{did_you_mean(body, model.bodies)} in {role} "
                         f"'{spec}'")
    point = [float(v) for v in m["point"].split(",")] if m["point"] else [0.0, 0.0, 0.0]
    return body, point


@dataclass
class Channel:
    """A resolved input (b: n-vector of generalized force per unit) or output (c: n-vector,
    derivative order 0/1/2, and a direct term per unit ground acceleration)."""
    name: str
    vector: np.ndarray
    order: int = 0
    unit: str = ""
    ground_feedthrough: float = 0.0
    is_ground_input: bool = False


def resolve_input(model, lin: LinearModel, spec: str, p=None) -> Channel:
    if spec in lin.inputs:
        j = lin.inputs.index(spec)
        unit = "m/s^2" if spec == "ground_acceleration" else "N or N m"
        return Channel(spec, lin.B[:, j].copy(), unit=unit,
                       is_ground_input=spec == "ground_acceleration")
    m = re.fullmatch(r"(?P<kind>force|torque):" + _POINT + r":(?P<axis>[xyz])", spec)
    if not m:
        raise InputError(f"unknown input '{spec}'{did_you_mean(spec, lin.inputs)}; expected one "
                         f"of {', '.join(lin.inputs) or '(no model inputs)'}, "
                         "force:BODY[@X,Y,Z]:AXIS or torque:BODY:AXIS")
    body, point = _body_and_point(model, m, spec, "input")
    axis = AXIS[m["axis"]]
    if m["kind"] == "force":
        J = point_jacobian(model, body, point, lin.q0, p)
        return Channel(spec, J[axis].copy(), unit="N")
    # torque: generalized force = partial angular velocities . torque
    k = model.bodies.index(body)
    J = _unit_rate_jacobian(
        model, lambda u: model.body_states(lin.q0, u, p=p)["angular_velocity"][k], lin.q0, p)
    return Channel(spec, J[axis].copy(), unit="N m")


_ORDERS = {"displacement": 0, "velocity": 1, "acceleration": 2}


def resolve_output(model, lin: LinearModel, spec: str, p=None, ground_direction=None) -> Channel:
    parts = spec.split(".")
    if parts[0] in lin.coordinates and len(parts) <= 2:
        order = _ORDERS.get(parts[1] if len(parts) == 2 else "displacement")
        if order is None:
            raise InputError(f"output '{spec}': after a coordinate give velocity or "
                             "acceleration")
        c = np.zeros(lin.n)
        c[lin.coordinates.index(parts[0])] = 1.0
        return Channel(spec, c, order, unit=["m or rad", "m/s or rad/s", "m/s^2 or rad/s^2"][order])
    m = re.fullmatch(_POINT + r"\.(?P<q>displacement|velocity|acceleration)\.(?P<axis>[xyz])", spec)
    if not m:
        raise InputError(f"unknown output '{spec}'{did_you_mean(spec, lin.coordinates)}; expected "
                         "a coordinate (optionally .velocity/.acceleration) or "
                         "BODY[@X,Y,Z].displacement|velocity|acceleration.x|y|z")
    body, point = _body_and_point(model, m, spec, "output")
    axis = AXIS[m["axis"]]
    J = point_jacobian(model, body, point, lin.q0, p)
    order = _ORDERS[m["q"]]
    feed = 0.0
    if order == 2 and ground_direction is not None:
        feed = float(ground_direction[axis])   # absolute = relative + ground acceleration
    return Channel(spec, J[axis].copy(), order, unit=["m", "m/s", "m/s^2"][order],
                   ground_feedthrough=feed)


# ----------------------------------------------------------------------------------------
# frequency response
# ----------------------------------------------------------------------------------------
@dataclass
class FrequencyResponse:
    """H(f) = output / input (complex) at frequencies f (Hz)."""
    frequencies_hz: np.ndarray
    response: np.ndarray
    input: str
    output: str
    input_unit: str = ""
    output_unit: str = ""
    info: dict = field(default_factory=dict)

    @property
    def magnitude(self):
        return np.abs(self.response)

    @property
    def phase_deg(self):
        return np.degrees(np.unwrap(np.angle(self.response)))

    def peaks(self, count=3, min_prominence=0.05):
        """Local maxima of |H| (frequency Hz, magnitude), largest first."""
        from scipy.signal import find_peaks
        mag = self.magnitude
        idx, props = find_peaks(mag, prominence=min_prominence * mag.max())
        idx = idx[np.argsort(mag[idx])[::-1]][:count]
        return [(float(self.frequencies_hz[i]), float(mag[i])) for i in idx]

    def to_dict(self):
        return {"input": self.input, "output": self.output, "input_unit": self.input_unit,
                "output_unit": self.output_unit,
                "frequencies_hz": self.frequencies_hz.tolist(),
                "magnitude": self.magnitude.tolist(), "phase_deg": self.phase_deg.tolist(),
                "peaks": [{"frequency_hz": f, "magnitude": m} for f, m in self.peaks()]}

    def plot(self, path=None, title=None, ax=None, label=None):
        return plot_frf([self], path, title=title, labels=[label] if label else None)


def frf(model, freqs_hz, input, output, lin: LinearModel | None = None, p=None, q0=None):
    """Frequency response between an input and an output of a compiled model (see module
    docstring for the specs). Uses one complex solve of (K - w^2 M + i w C) per frequency.

    A horizontal force on the pendulum's bob (1 m below the pivot) turns it by -1/(m g)
    rad/N statically:

    >>> import kanegen
    >>> h = frf(kanegen.load("pendulum"), [0.0, 0.3], "force:bob@0,0,-1:x", "bob_ry")
    >>> print(f"{h.response[0].real:.5f} rad/N")
    -0.10194 rad/N
    """
    lin = lin or model.linearize(q0=q0, p=p)
    ground_dir = _ground_direction(model, lin)
    inp = resolve_input(model, lin, input, p)
    out = resolve_output(model, lin, output, p, ground_dir if inp.is_ground_input else None)
    f = np.asarray(freqs_hz, dtype=float)
    H = receptance_vector(lin, f, inp.vector) @ out.vector
    w = 2 * np.pi * f
    H = H * (1j * w) ** out.order + out.ground_feedthrough
    return FrequencyResponse(f, H, input, output, inp.unit, out.unit,
                             {"model": model.name, "q0": lin.q0.tolist()})


def receptance_vector(lin: LinearModel, freqs_hz, b) -> np.ndarray:
    """X(f) = (K - w^2 M + i w C)^-1 b for each frequency (len(f) x n, complex)."""
    out = np.empty((len(freqs_hz), lin.n), dtype=complex)
    for i, f in enumerate(freqs_hz):
        w = 2 * np.pi * f
        out[i] = sla.solve(lin.K - w * w * lin.M + 1j * w * lin.C, b, check_finite=False)
    return out


def _ground_direction(model, lin):
    if "ground_acceleration" not in lin.inputs:
        return None
    # the response of every body to a unit ground acceleration at rest: ground direction
    n = model.n
    j = lin.inputs.index("ground_acceleration")
    w = np.zeros(len(lin.inputs))
    w[j] = 1.0
    acc = model.body_states(lin.q0, np.zeros(n), np.zeros(n), inputs=w)["acceleration"][0]
    return acc


# ----------------------------------------------------------------------------------------
# time responses and spectra
# ----------------------------------------------------------------------------------------
def time_response(model, t, input, output, kind="step", lin: LinearModel | None = None, p=None):
    """Unit step or unit impulse response of the linear model, input -> output (same specs as
    :func:`frf`), at times t (s) from rest at the equilibrium. Returns the output samples.

    Exact for the linear model: the state-space solution by the matrix exponential
    (scipy.signal), not a numerical integration."""
    from scipy import signal
    if kind not in ("step", "impulse"):
        raise InputError(f"kind must be 'step' or 'impulse', got {kind!r}")
    lin = lin or model.linearize(p=p)
    ground_dir = _ground_direction(model, lin)
    inp = resolve_input(model, lin, input, p)
    out = resolve_output(model, lin, output, p, ground_dir if inp.is_ground_input else None)
    n = lin.n
    A, _ = lin.state_matrices()
    B = np.concatenate([np.zeros(n), lin.mass_inverse @ inp.vector])[:, None]
    if out.order == 0:
        C, D = np.concatenate([out.vector, np.zeros(n)]), 0.0
    elif out.order == 1:
        C, D = np.concatenate([np.zeros(n), out.vector]), 0.0
    else:  # acceleration: c . qdd = c . (A x + B w)[n:]
        C, D = (out.vector @ A[n:]), float(out.vector @ B[n:, 0]) + out.ground_feedthrough
    sys = signal.StateSpace(A, B, C[None, :], np.array([[D]]))
    t = np.asarray(t, dtype=float)
    if kind == "step":
        _, y = signal.step(sys, T=t)
    else:
        if D != 0.0:
            raise InputError("the impulse response of an output with direct feedthrough "
                             "contains a Dirac impulse; use a displacement or velocity output")
        _, y = signal.impulse(sys, T=t)
    return np.asarray(y, dtype=float)


def spectrum(t, y, window=None):
    """One-sided amplitude spectrum of a uniformly sampled signal: (f Hz, |Y| in signal units,
    scaled so a sine of amplitude A gives A)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    dt = t[1] - t[0]
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0):
        raise InputError("spectrum needs uniformly sampled data")
    w = np.ones_like(y) if window is None else window(len(y))
    Y = np.fft.rfft((y - y.mean()) * w)
    f = np.fft.rfftfreq(len(y), dt)
    return f, 2 * np.abs(Y) / w.sum()


def spectrum_peaks(f, mag, f_max=None, count=3, min_prominence=0.05):
    from scipy.signal import find_peaks
    sel = np.ones_like(f, dtype=bool) if f_max is None else f <= f_max
    idx, _ = find_peaks(mag[sel], prominence=min_prominence * mag[sel].max())
    idx = idx[np.argsort(mag[sel][idx])[::-1]][:count]
    return [(float(f[sel][i]), float(mag[sel][i])) for i in idx]


# ----------------------------------------------------------------------------------------
# plots
# ----------------------------------------------------------------------------------------
def plot_frf(responses, path=None, title=None, labels=None, log_magnitude=False):
    """Bode-style plot (magnitude and phase against frequency) of one or more responses."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    for i, r in enumerate(responses):
        lab = labels[i] if labels else f"{r.output} / {r.input}"
        a1.plot(r.frequencies_hz, r.magnitude, label=lab)
        a2.plot(r.frequencies_hz, r.phase_deg)
    if log_magnitude:
        a1.set_yscale("log")
    r0 = responses[0]
    unit = f"{r0.output_unit} / {r0.input_unit}" if r0.output_unit != r0.input_unit else "-"
    a1.set_ylabel(f"|H| ({unit})")
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (Hz)")
    a1.set_title(title or f"{r0.info.get('model', '')}: frequency response")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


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
    from .expressions import evaluate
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
