"""Stage 9: validation — compare a model with measurements, and say where it fails.

Measurement files (fixed formats, SI units, angles in rad):

* time domain: CSV with header ``t,<channel>,...``; t in s, uniformly sampled, increasing;
* frequency domain: CSV with header ``f,<channel>.re,<channel>.im,...``; f in Hz; each channel
  one complex transfer function, named ``OUTPUT/INPUT`` (or ``OUTPUT`` when the model has one
  input).

A channel is a model coordinate or an ``[[output]]`` the model file defines. Columns named after
a model input (a load, ``ground_acceleration``) are measured inputs: they drive the simulation.

:func:`compare` simulates the model with the data's inputs and initial state and returns a
:class:`Comparison`: per channel the normalised RMS error rms(model - data) / rms(data), the
worst time windows (or frequency ranges), the error per octave band, and how the error depends
on amplitude and time.
"""
from __future__ import annotations

import csv
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError, did_you_mean
from .runtime import single_blas_thread

MIN_SAMPLES = 16
MAX_ANGLE_RAD = 50.0   # larger angle samples almost always mean degrees were written


@dataclass
class Measurement:
    """Measured data: ``x`` is t (s) or f (Hz); ``channels`` name -> samples (complex for FRF
    data); ``inputs`` measured input channels name -> samples."""
    kind: str                    # "time" or "frequency"
    x: np.ndarray
    channels: dict
    inputs: dict = field(default_factory=dict)
    source: str = ""


def _fail(source, message, column=None, line=None):
    where = source
    if line is not None:
        where += f": line {line}"
    if column is not None:
        where += f": column '{column}'"
    return InputError(f"{where}: {message}")


def _open_text(path: Path, src: str):
    """The measurement file as a text stream: a UTF-8 or UTF-16 byte-order mark is honoured,
    UTF-16 without one is recognised by its NUL bytes, other text is read as UTF-8 and, if it
    is not, as Latin-1 (the numbers are ASCII either way; only header names could differ)."""
    import io
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise InputError(f"{src}: cannot read measurement file: {exc.strerror}") from None
    head = fh.read(4096)
    fh.seek(0)
    if head.startswith(b"\xef\xbb\xbf"):
        encoding = "utf-8-sig"
    elif head.startswith((b"\xff\xfe", b"\xfe\xff")):
        encoding = "utf-16"
    elif head.count(b"\0") > len(head) // 4:
        encoding = "utf-16-le" if head[1:2] == b"\0" else "utf-16-be"
    elif b"\0" in head:
        fh.close()
        raise InputError(f"{src}: not a text file (NUL bytes); expected a CSV in UTF-8")
    else:
        try:
            head.decode("utf-8")
            encoding = "utf-8"
        except UnicodeDecodeError as exc:
            # a multi-byte character cut by the 4096-byte window is still UTF-8
            encoding = "utf-8" if exc.start >= len(head) - 3 else "latin-1"
    return io.TextIOWrapper(fh, encoding=encoding, newline=""), encoding


def _last_digit(cell: str) -> float:
    """The value of one unit in the last printed digit of a number's text (0.0013 -> 1e-4)."""
    text = cell.strip().lower()
    mantissa, _, exponent = text.partition("e")
    decimals = len(mantissa.partition(".")[2])
    try:
        return 10.0 ** (int(exponent or 0) - decimals)
    except (ValueError, OverflowError):
        return 0.0


PROGRESS_BYTES = 16 << 20   # report progress every 16 MB of a large file


def _read_table(path: Path, src: str, progress=None):
    """(header, values array, unit of the first column's last printed digit).

    Large files stream through NumPy's C parser in blocks (a 200 MB file in seconds, in about
    the memory of its values); a file it cannot parse is read again line by line for an
    error that names the line and the column."""
    fh, encoding = _open_text(path, src)
    size = path.stat().st_size
    with fh:
        try:
            first = fh.readline()
            while first and not first.strip():
                first = fh.readline()
        except UnicodeDecodeError:
            raise _undecodable(src, encoding) from None
        if not first.strip():
            raise _fail(src, "empty file; expected a header 't,<channel>,...' or "
                             "'f,<ch>.re,<ch>.im'")
        try:
            header = [h.strip() for h in next(csv.reader([first]))]
        except csv.Error as exc:
            raise InputError(f"{src}: line 1: not a CSV header ({exc})") from None
        sample, done = [], 0

        def lines():
            nonlocal done
            count = 0
            for line in fh:
                if len(sample) < 2000:
                    sample.append(line)
                count += len(line)
                if progress is not None and count - done >= PROGRESS_BYTES:
                    done = count
                    progress(min(count / max(size, 1), 1.0))
                if line.strip():
                    yield line
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")     # an empty body is reported below
                arr = np.loadtxt(lines(), delimiter=",", dtype=float, ndmin=2, comments=None,
                                 encoding=None)
            if arr.size and arr.shape[1] != len(header):
                raise ValueError("column count")
            arr = arr.reshape(-1, len(header))
        except UnicodeDecodeError:
            raise _undecodable(src, encoding) from None
        except ValueError:
            arr = None
    if arr is None:          # locate the problem exactly
        fh, _ = _open_text(path, src)
        try:
            with fh:
                rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
        except UnicodeDecodeError:
            raise _undecodable(src, encoding) from None
        except csv.Error as exc:
            raise InputError(f"{src}: not a CSV file ({exc})") from None
        _check_rows(src, header, rows[1:])
        raise _fail(src, "cannot read the numbers (unexpected format)")
    if progress is not None:
        progress(1.0)
    try:
        rows = [r for r in csv.reader(sample) if r and any(c.strip() for c in r)]
    except csv.Error:
        rows = []
    digit = max((_last_digit(r[0]) for r in rows), default=0.0)
    return header, arr, digit


def _undecodable(src, encoding):
    return InputError(f"{src}: cannot decode the file as {encoding}; save it as UTF-8")


def _check_rows(src, header, rows):
    """Raise the first problem of a table read line by line, with its line and column."""
    for ln, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise _fail(src, f"expected {len(header)} values, got {len(row)}", line=ln)
        for col, cell in zip(header, row, strict=False):
            cell = cell.strip()
            if not cell:
                raise _fail(src, "NaN or empty value", col, ln)
            try:
                float(cell)
            except ValueError:
                raise _fail(src, f"'{cell[:40]}' is not a number", col, ln) from None


def read_measurement(path, model, progress=None) -> Measurement:
    """Read and check a measurement CSV against a compiled model's channels.

    ``progress``: optional callable taking the fraction read (0..1), called every 16 MB.
    A time column printed with few decimals (a 3 kHz record at 7 decimals) is uniform when
    its steps agree within that printed precision; it is then replaced by the exact grid."""
    path = Path(path)
    src = str(path)
    if path.is_dir():
        raise InputError(f"{src}: is a folder; expected a measurement CSV file")
    header, arr, t_digit = _read_table(path, src, progress)
    if header[0] not in ("t", "f"):
        raise _fail(src, f"first column must be 't' (s) or 'f' (Hz), got '{header[0][:40]}'",
                    line=1)
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise _fail(src, "column appears twice", dup, 1)
    if arr.shape[0] < MIN_SAMPLES:
        raise _fail(src, f"only {arr.shape[0]} samples; at least {MIN_SAMPLES} are needed")
    for j, col in enumerate(header):
        bad = np.where(~np.isfinite(arr[:, j]))[0]
        if len(bad) == arr.shape[0]:
            raise _fail(src, "column is empty (no numeric values)", col)
        if len(bad):
            raise _fail(src, "NaN or empty value", col, int(bad[0]) + 2)
    x = arr[:, 0]
    d = np.diff(x)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        raise _fail(src, f"'{header[0]}' must increase strictly (value {x[k + 1]:g} after "
                    f"{x[k]:g})", header[0], k + 3)
    kind = "time" if header[0] == "t" else "frequency"
    if kind == "time":
        step = (x[-1] - x[0]) / (len(x) - 1)
        # each printed time is rounded by up to half its last digit: steps differ by up to one
        tol = 1e-6 * step + 1e-12 + min(1.01 * t_digit, 0.25 * step)
        dev = np.abs(d - step)
        if dev.max() > tol:
            k = int(np.argmax(dev))
            raise _fail(src, f"time is not uniformly sampled (step {d[k]:g} s at line {k + 3}, "
                        f"mean step {step:g} s); resample to a uniform grid", "t", k + 3)
        x = x[0] + step * np.arange(len(x))
    known = channel_names(model)
    channels, inputs = {}, {}
    cols = header[1:]
    if kind == "time":
        for j, col in enumerate(cols, start=1):
            if col in model.inputs:
                inputs[col] = arr[:, j]
            elif col in known:
                channels[col] = arr[:, j]
                if col in model.coordinates and _is_angle(model, col) and \
                        np.max(np.abs(arr[:, j])) > MAX_ANGLE_RAD:
                    raise _fail(src, f"angle channel reaches {np.max(np.abs(arr[:, j])):.4g} rad; "
                                "angles must be in rad (were degrees written?)", col)
            else:
                raise _fail(src, f"unknown channel{did_you_mean(col, known + model.inputs)}; "
                            f"channels of model '{model.name}': coordinates "
                            f"{', '.join(model.coordinates[:12])}"
                            f"{'...' if len(model.coordinates) > 12 else ''}"
                            f"; outputs {', '.join(model.outputs) or 'none'}; inputs "
                            f"{', '.join(model.inputs) or 'none'}", col, 1)
    else:
        names = {}
        for j, col in enumerate(cols, start=1):
            if not (col.endswith(".re") or col.endswith(".im")):
                raise _fail(src, "frequency-domain columns are '<channel>.re' and "
                            "'<channel>.im'", col, 1)
            names.setdefault(col[:-3], {})[col[-2:]] = arr[:, j]
        for name, parts in names.items():
            if set(parts) != {"re", "im"}:
                raise _fail(src, "needs both .re and .im columns", name, 1)
            frf_channel(model, name, src)   # checks the output and input names
            channels[name] = parts["re"] + 1j * parts["im"]
        if np.any(x < 0):
            raise _fail(src, "frequencies must be >= 0 Hz", "f")
    if not channels:
        raise _fail(src, "no model channel among the columns (only inputs?)")
    return Measurement(kind, x, channels, inputs, src)


def _is_angle(model, coordinate) -> bool:
    kinds = model.metadata.get("coordinate_kinds", [])
    i = model.coordinates.index(coordinate)
    return i < len(kinds) and kinds[i] == "r"


def channel_names(model) -> list:
    return list(model.coordinates) + list(model.outputs)


def frf_channel(model, name, src=""):
    """'OUTPUT/INPUT' (or 'OUTPUT' for a one-input model) -> (output, input)."""
    if "/" in name:
        out, inp = name.split("/", 1)
    elif len(model.inputs) == 1:
        out, inp = name, model.inputs[0]
    else:
        raise _fail(src, f"name FRF channels OUTPUT/INPUT (the model has inputs "
                    f"{', '.join(model.inputs) or 'none'})", name, 1)
    if out not in channel_names(model):
        raise _fail(src, f"unknown output '{out}'{did_you_mean(out, channel_names(model))}",
                    name, 1)
    if inp not in model.inputs:
        raise _fail(src, f"unknown input '{inp}'{did_you_mean(inp, model.inputs)}", name, 1)
    return out, inp


def output_spec(model, name) -> str:
    """An analysis-style output spec for a channel (coordinate or model-file output)."""
    if name in model.coordinates:
        return name
    o = model.outputs[name]
    pt = ",".join(repr(float(v)) for v in o["point"])
    return f"{o['body']}@{pt}.{o['quantity']}.{o['axis']}"


# ----------------------------------------------------------------------------------------
# model responses at the data's samples
# ----------------------------------------------------------------------------------------
def simulate_channels(model, data: Measurement, params=None, linear=None, fit_initial=True):
    """Simulate the model over the data's time grid with its measured inputs and initial state;
    returns ({channel: model samples}, simulation result).

    The initial state of the measured coordinates is estimated from the data: first from a
    quadratic through the first samples, then (``fit_initial``) refined by up to three Gauss-Newton
    step on the whole record -- a finite difference of noisy samples would start the model
    with a wrong rate, whose lightly damped transient then pollutes the whole comparison.
    """
    t = data.x
    inputs = measured_inputs(data)
    pv = model.param_vector(params)
    x0 = np.concatenate([model.equilibrium(pv), np.zeros(model.n)])
    k = 7   # a local fit: over a longer window a quadratic no longer follows an oscillation
    measured = []
    for name, v in data.channels.items():
        if name in model.coordinates:
            i = model.coordinates.index(name)
            c2, c1, c0 = np.polyfit(t[:k] - t[0], v[:k], 2)
            x0[i], x0[model.n + i] = c0, c1
            measured += [i, model.n + i]
    out, res = _channels_from(model, data, pv, inputs, linear, x0)
    for _ in range(3 if fit_initial and measured and len(measured) <= 12 else 0):
        r0 = _stack(out, data)
        scale = np.array([max(np.std(data.channels[model.coordinates[j % model.n]]), 1e-9)
                          * (1.0 if j < model.n else 2 * np.pi / max(t[-1] - t[0], 1e-9) * 10)
                          for j in measured])
        J = np.empty((len(r0), len(measured)))
        for col, (j, h) in enumerate(zip(measured, 1e-3 * scale, strict=False)):
            xp = x0.copy()
            xp[j] += h
            J[:, col] = (_stack(_channels_from(model, data, pv, inputs, linear, xp)[0], data)
                         - r0) / h
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r0))):
            break
        step, *_ = np.linalg.lstsq(J, -r0, rcond=None)
        x1 = x0.copy()
        x1[measured] += step
        out1, res1 = _channels_from(model, data, pv, inputs, linear, x1)
        gain = np.sum(r0 ** 2) - np.sum(_stack(out1, data) ** 2)
        if gain <= 0:
            break
        out, res, x0 = out1, res1, x1
        if gain < 1e-6 * np.sum(r0 ** 2):
            break
    return out, res


def _stack(sim, data):
    """Residuals of all channels, each scaled by its data rms, as one vector."""
    parts = []
    for name, d in data.channels.items():
        s = np.sqrt(np.mean(np.abs(d) ** 2)) or 1.0
        parts.append((sim[name] - d) / s)
    return np.concatenate(parts)




class SampledInputs(dict):
    """Measured inputs as samples on a time grid: a dict of name -> callable of t (linear
    interpolation, what every consumer of an ``inputs`` dict understands) that also keeps the
    samples, so :func:`integrate` can hand them to the C integrator or to the exact linear
    solution without calling back into Python."""

    def __init__(self, t, samples: dict):
        self.t = np.asarray(t, dtype=float)
        self.samples = {k: np.asarray(v, dtype=float) for k, v in samples.items()}
        self._vanish = {}
        super().__init__({k: (lambda tk, v=v: float(np.interp(tk, self.t, v)))
                          for k, v in self.samples.items()})

    def on_grid(self, model, t):
        """(w, flags) on the grid ``t``: w (len(t), padded input count) holds the samples in
        the model's input order, flags marks the sampled channels (None: every input is
        sampled; the others come from the model's laws). None when the samples are not on t."""
        t = np.asarray(t, dtype=float)
        if len(t) != len(self.t) or not np.array_equal(t, self.t):
            return None
        n_alloc = max(len(model.inputs), 1)
        w, flags = np.zeros((len(t), n_alloc)), np.zeros(n_alloc, dtype=np.intc)
        for j, name in enumerate(model.inputs):
            if name in self.samples:
                w[:, j], flags[j] = self.samples[name], 1
        return w, (None if flags[:len(model.inputs)].all() else flags)

    def laws_vanish(self, model, pv, flags):
        """Whether the inputs left to the model's laws are zero on the grid and at the laws'
        breakpoints (a pulse of zero amplitude): then the samples alone drive the model."""
        key = (id(model), np.asarray(pv).tobytes())
        if key not in self._vanish:
            free = [j for j in range(len(model.inputs)) if not flags[j]]
            times = np.concatenate([self.t, model.kernels.breakpoints(pv)])
            self._vanish[key] = all(not np.any(model.input_vector(tk, pv)[free])
                                    for tk in times)
        return self._vanish[key]


def measured_inputs(data):
    """The measurement's input columns as :class:`SampledInputs` (None without any)."""
    return SampledInputs(data.x, data.inputs) if data.inputs else None


class _Diverged(InputError):
    """A simulation whose state ran away (raised from inside the integrator's callback)."""


def integrate(model, t, x0, pv, inputs=None, linear=None, rtol=1e-8, atol=1e-10,
              method="auto"):
    """The model's response at the samples ``t`` (s) from state ``x0``: the same equations as
    :func:`kanegen.runtime.simulate` -- the nonlinear kernels, or the linearised
    M0 x'' + C x' + K x = B w about the equilibrium.

    ``inputs``: None (the model's time laws), a dict as :meth:`CompiledModel.input_vector`
    takes, or :class:`SampledInputs` (measured inputs, linear between their samples).

    method "auto" picks, in order:
      * the linear model on a uniform grid, with no inputs or with every input sampled on ``t``:
        its exact solution (matrix exponential; a first-order hold is exact for a linearly
        interpolated input);
      * "dopri": the generated C integrator (Dormand-Prince 5(4), every step ending on the next
        sample, so the kinks of a sampled input cost nothing): one Python call per simulation;
      * "lsoda": LSODA through ``scipy.integrate.odeint`` with the kernels' exact Jacobian, for
        inputs given as Python callables, and as the fallback when the explicit method meets a
        stiff system (more than 20000 steps in one sample interval).
    The integration restarts at the edges of the model's own input laws (pulses, sweeps)."""
    from .runtime import SimulationResult
    t = np.asarray(t, dtype=float)
    n = model.n
    x = np.array(x0, dtype=float)
    if linear is None:
        linear = "large_motion" not in model.effects
    if method not in ("auto", "dopri", "lsoda"):
        raise InputError(f"integrate: method must be 'auto', 'dopri' or 'lsoda', got {method!r}")
    bound2 = (1e8 * (1.0 + float(np.max(np.abs(x))))) ** 2   # a diverging trial stops early
    on_grid = inputs.on_grid(model, t) if isinstance(inputs, SampledInputs) else None
    sampled = on_grid is not None
    w, flags = on_grid if sampled else (None, None)
    all_sampled = sampled and (flags is None or inputs.laws_vanish(model, pv, flags))
    if model.inputs and inputs is not None and not sampled and method == "dopri":
        raise InputError("integrate: method 'dopri' takes inputs as samples on t "
                         "(SampledInputs) or the model's own laws")
    lin_system = None
    if linear:
        lin = model.linearize(p=pv)
        Minv = lin.mass_inverse
        A, B_state = lin.state_matrices()
        Bm = B_state[n:]
        q0 = np.concatenate([lin.q0, np.zeros(n)])
        # small-motion kinematics, but joint laws (friction, cubic springs) in full
        law = model.joint_law_remainder(pv, lin.q0)
        lin_system = (A, Bm, q0, law, Minv)
        if method == "auto":
            ww = w if all_sampled else None
            exact = (_exact_linear(model, t, x, pv, inputs, A, Bm, q0, ww) if law is None else
                     _exponential_laws(model, t, x, pv, A, Bm, q0, ww, law, Minv))
            if exact is not None:
                return SimulationResult(t, exact[:, :n], exact[:, n:], list(model.coordinates),
                                        model.name, {"linear": True, "restarts": 0,
                                                     "method": "exact" if law is None else
                                                     "exponential", "joint_laws": law is not None})
    # restart where an input law the model still computes has a jump or a kink (measured
    # inputs on t replace every law)
    edges = [] if all_sampled else [b for b in model.kernels.breakpoints(pv)
                                    if t[0] < b < t[-1]]
    if edges and len(t) > 1:   # an edge a rounding error off a sample is that sample
        near = np.clip(np.searchsorted(t, edges), 1, len(t) - 1)
        near = np.where(np.abs(t[near - 1] - edges) < np.abs(t[near] - edges), near - 1, near)
        tol = 1e-9 * (np.abs(edges) + float(np.min(np.diff(t))))
        edges = sorted(set(np.where(np.abs(t[near] - edges) < tol, t[near], edges)))
        edges = [float(b) for b in edges if t[0] < b < t[-1]]
    pieces = [t[0], *edges, t[-1]]
    use_c = (not linear and method in ("auto", "dopri") and (sampled or inputs is None or
                                                            not model.inputs))
    out = np.empty((len(t), 2 * n))
    info = {"linear": bool(linear), "restarts": len(pieces) - 2, "rhs_evaluations": 0}
    with single_blas_thread():
        for k, (a, b) in enumerate(zip(pieces[:-1], pieces[1:], strict=False)):
            last = k == len(pieces) - 2
            sel = np.where((t >= a) & ((t <= b) if last else (t < b)))[0]
            starts_on_sample = len(sel) > 0 and t[sel[0]] == a
            inner = t[sel[1:]] if starts_on_sample else t[sel]
            grid = np.concatenate([[a], inner, [] if last else [b]])
            y = None
            if use_c:
                wg = None if w is None else np.column_stack(
                    [np.interp(grid, t, col) for col in w.T])   # samples at the piece's grid
                y = _dopri(model, grid, x, pv, wg, None if all_sampled else flags, rtol, atol,
                           bound2, info)
                if y is None and method == "dopri":
                    raise InputError(f"integration of model '{model.name}' is too stiff for "
                                     "the explicit method near t = "
                                     f"{info['t_stiff']:g} s; use method='lsoda'")
            if y is None:
                y = _lsoda(model, grid, x, pv, inputs, lin_system, rtol, atol, bound2)
                info["method"] = "lsoda"
            else:
                info["method"] = "dopri"
            keep = y[(0 if starts_on_sample else 1):(len(grid) if last else len(grid) - 1)]
            out[sel] = keep
            x = y[-1].copy()
    return SimulationResult(t, out[:, :n], out[:, n:], list(model.coordinates), model.name,
                            info)


MAX_STEPS = 3000    # explicit steps in one sample interval before the system counts as stiff
DOPRI_CHUNK = 32    # samples handed to the C integrator a call
# rhs evaluations a sample (7 a step) beyond which a trial counts as stiff: the implicit method
# (LSODA) is then the faster one (the double pendulum of tests/test_diagnose.py: 17 a sample
# on average over the fits of one diagnosis)
STIFF_EVALUATIONS_PER_SAMPLE = 2000


def _dopri(model, grid, x, pv, w, flags, rtol, atol, bound2, info):
    """States on ``grid`` by the generated C integrator; None when it meets a stiff system.

    The grid goes to C a chunk of samples at a time, so that a stiff trial (a fit trying a
    huge damper: 73 million evaluations, 32 s for one 800-sample record of a double pendulum)
    is recognised within one chunk, by its evaluations a sample, and handed to the implicit
    method instead of being stepped through explicitly."""
    y = np.empty((len(grid), 2 * model.n))
    y[0] = x
    start = 0
    while start < len(grid) - 1:
        end = min(start + DOPRI_CHUNK, len(grid) - 1)
        wc = None if w is None else np.ascontiguousarray(w[start:end + 1])
        part = np.empty((end - start + 1, 2 * model.n))
        status, t_reached, evals = model.kernels.integrate(
            np.ascontiguousarray(grid[start:end + 1]), np.ascontiguousarray(y[start]), pv, wc,
            flags, rtol, atol, 0.0, MAX_STEPS, bound2, part)
        info["rhs_evaluations"] += int(evals)
        if status == 3:
            raise _Diverged(f"integration of model '{model.name}' diverged near t = "
                            f"{t_reached:g} s")
        if status != 0 or evals > STIFF_EVALUATIONS_PER_SAMPLE * (end - start):
            info["t_stiff"] = t_reached if status != 0 else float(grid[start])
            return None
        y[start + 1:end + 1] = part[1:]
        start = end
    return y


def _lsoda(model, grid, x, pv, inputs, lin_system, rtol, atol, bound2):
    """States on ``grid`` by LSODA (scipy.integrate.odeint keeps the output grid inside
    Fortran: about 7x faster than solve_ivp's LSODA), with the exact Jacobian."""
    from scipy.integrate import odeint
    n = model.n
    if lin_system is not None:
        A, Bm, q0, law, Minv = lin_system
        n_in = len(model.inputs)

        def fun(tk, y):
            if not y.dot(y) < bound2:   # NaN too
                raise _Diverged(f"integration of model '{model.name}' diverged near t = "
                                f"{tk:g} s")
            dy = A @ (y - q0)
            if n_in:
                dy[n:] += Bm @ model.input_vector(tk, pv, inputs)[:n_in]
            if law is not None:   # the joint laws' nonlinear remainder
                dy[n:] += Minv @ law(y[:n], y[n:])
            return dy

        def jac(tk, y):
            return A
    else:
        f = model.rhs_function(pv, inputs)
        kern = model.kernels
        zero_in = model.input_vector(0.0, pv)
        J = np.empty((2 * n, 2 * n))

        def fun(tk, y):
            if not y.dot(y) < bound2:   # NaN too
                raise _Diverged(f"integration of model '{model.name}' diverged near t = "
                                f"{tk:g} s")
            return f(tk, y)

        def jac(tk, y):
            w = zero_in if not model.inputs else model.input_vector(tk, pv, inputs)
            kern.rhs_jacobian(float(tk), np.ascontiguousarray(y, dtype=float), pv, w, J)
            return J
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        y, info = odeint(fun, x, grid, Dfun=jac, rtol=rtol, atol=atol, tfirst=True,
                         full_output=True, mxstep=20000)
    if info["message"] != "Integration successful." or not np.all(np.isfinite(y)):
        rows = np.where(~np.all(np.isfinite(y), axis=1))[0]
        bad = grid[rows[0]] if len(rows) else grid[-1]
        raise InputError(f"integration of model '{model.name}' failed near t = "
                         f"{bad:g} s ({info['message'].strip()})")
    return y


def _grid_step(t, n_inputs, w):
    """The step of a uniform grid on which a solution of first-order-hold inputs is exact:
    None when t is not uniform (or too short), or the model has inputs not given as samples."""
    if len(t) < 2:
        return None
    dt = float(t[1] - t[0])
    if dt <= 0 or np.max(np.abs(np.diff(t) - dt)) > 1e-9 * dt:
        return None
    if n_inputs and w is None:
        return None
    return dt


def _exponential_laws(model, t, x, pv, A, Bm, q0, w, law, Minv, substeps=2, tol=1e-10):
    """x(t_k) of the small-oscillation model with nonlinear joint laws, x' = A (x - q0) + B w
    + [0; M0^-1 g(q, u)], g the laws' remainder (see CompiledModel.joint_law_remainder), on a
    uniform grid: an exponential integrator in C (kg_integrate_laws) -- the linear part exact
    (stiff joints cost nothing), inputs and g held first-order over each of ``substeps`` steps
    per sample interval, the end value of g by fixed-point iteration (a small correction).
    None when the grid or the inputs do not allow it, or the fixed point fails (then LSODA
    integrates the same system)."""
    from scipy.linalg import expm
    n2 = A.shape[0]
    n = n2 // 2
    m = len(model.inputs)
    dt = _grid_step(t, m, w)
    if dt is None:
        return None
    h = dt / substeps
    active = np.ascontiguousarray(law.active, dtype=np.intc)
    na = len(active)
    B = np.zeros((n2, m + na))
    B[n:, :m] = Bm
    B[n:, m:] = Minv[:, active]
    mv = m + na
    Maug = np.zeros((n2 + 2 * mv, n2 + 2 * mv))
    Maug[:n2, :n2], Maug[:n2, n2:n2 + mv] = A, B
    Maug[n2:n2 + mv, n2 + mv:] = np.eye(mv)
    E = expm(Maug * h)
    Phi, G0, G1 = E[:n2, :n2], E[:n2, n2:n2 + mv], E[:n2, n2 + mv:] / h

    def block(M, cols):   # at least one column: the C side takes a pointer to [0, 0]
        out = np.zeros((n2, max(cols.stop - cols.start, 1)))
        out[:, :cols.stop - cols.start] = M[:, cols]
        return np.ascontiguousarray(out)
    n_alloc = max(m, 1)
    wv = np.zeros((len(t), n_alloc)) if w is None else np.ascontiguousarray(w[:, :n_alloc])
    y0 = np.ascontiguousarray(np.asarray(x, dtype=float) - q0)
    out = np.empty((len(t), n2))
    status = model.kernels.integrate_laws(
        substeps, y0, pv, wv, m, np.ascontiguousarray(Phi), block(G0, slice(0, m)),
        block(G1, slice(0, m)), active, block(G0, slice(m, mv)), block(G1, slice(m, mv)),
        np.ascontiguousarray(law.q0, dtype=float), np.ascontiguousarray(law.F0),
        np.ascontiguousarray(law.kd), np.ascontiguousarray(law.cd), tol, 50,
        1e16 * (1.0 + float(y0 @ y0)), out)
    if status == 3:
        raise _Diverged(f"the model '{model.name}' diverges")
    if status != 0:
        return None
    return out + q0


def _exact_linear(model, t, x, pv, inputs, A, Bm, q0, w):
    """x(t_k) of x' = A (x - q0) + B w on a uniform grid, exactly: x_{k+1} - q0 = Phi (x_k - q0)
    + G0 w_k + G1 (w_{k+1} - w_k) / dt from one matrix exponential of the system augmented
    with a linearly varying input; None when the grid or the inputs do not allow it (inputs
    from laws or callables: ``w`` the sampled inputs on t, or None)."""
    from scipy.linalg import expm
    n2 = A.shape[0]
    m = len(model.inputs)
    dt = _grid_step(t, m, w)
    if dt is None:
        return None
    out = np.empty((len(t), n2))
    y = np.asarray(x, dtype=float) - q0
    if not m:
        Phi = expm(A * dt)
        for k in range(len(t)):
            out[k] = y
            y = Phi @ y
    else:
        B = np.vstack([np.zeros((n2 // 2, m)), Bm])
        M = np.zeros((n2 + 2 * m, n2 + 2 * m))
        M[:n2, :n2], M[:n2, n2:n2 + m] = A, B
        M[n2:n2 + m, n2 + m:] = np.eye(m)
        E = expm(M * dt)
        Phi, G0, G1 = E[:n2, :n2], E[:n2, n2:n2 + m], E[:n2, n2 + m:]
        w = w[:, :m]
        dw = np.diff(w, axis=0) / dt
        for k in range(len(t)):
            out[k] = y
            if k < len(t) - 1:
                y = Phi @ y + G0 @ w[k] + G1 @ dw[k]
    if not np.all(np.isfinite(out)):
        raise _Diverged(f"the linear model '{model.name}' diverges")
    return out + q0


def _channels_from(model, data, pv, inputs, linear, x0):
    """The model's samples of every data channel, simulated from x0; body-point outputs along
    the whole trajectory in one C loop."""
    t = data.x
    res = integrate(model, t, x0, pv, inputs, linear)
    out = {}
    need_acc = any(n in model.outputs and model.outputs[n]["quantity"] == "acceleration"
                   for n in data.channels)
    qdd = None
    if need_acc and res.info["linear"]:
        # the linear trajectory's own acceleration (the nonlinear rhs at its states is not
        # the derivative of its rates)
        lin = model.linearize(p=pv)
        w = model.input_samples(t, pv, inputs)[:, :len(model.inputs)]
        rhs = -(res.q - lin.q0) @ lin.K.T - res.u @ lin.C.T
        if model.inputs:
            rhs += w @ lin.B.T
        law = model.joint_law_remainder(pv, lin.q0)   # the laws in full, as integrated
        if law is not None:
            rhs += np.array([law(q, u) for q, u in zip(res.q, res.u, strict=False)])
        qdd = np.linalg.solve(lin.M, rhs.T).T
    elif need_acc:
        qdd = model.accelerations(t, res.q, res.u, pv, inputs)
    for name in data.channels:
        if name in model.coordinates:
            out[name] = res[name]
            continue
        o = model.outputs[name]
        s = model.point_trajectory(o["body"], o["point"], t, res.q, res.u, qdd, pv, inputs)
        out[name] = s[o["quantity"] if o["quantity"] != "displacement" else "position"][
            :, "xyz".index(o["axis"])]
    return out, res


def synthetic_measurement(model, t, channels, inputs=None, x0=None, params=None, noise=0.0,
                          seed=0, linear=None, path=None) -> Measurement:
    """A measurement made with a model: its ``channels`` (coordinates or ``[[output]]`` names)
    simulated on the uniform grid ``t`` (s) from ``x0`` (default: rest at the equilibrium),
    driven by ``inputs`` (name -> samples on t, kept as measured input columns), plus white
    noise of ``noise`` times each channel's standard deviation (fixed ``seed``). Written as a
    time-domain CSV when ``path`` is given. For testing a model-vs-measurement workflow on data
    whose truth is known."""
    t = np.asarray(t, dtype=float)
    known = channel_names(model)
    for c in channels:
        if c not in known:
            raise InputError(f"synthetic_measurement: model '{model.name}' has no channel "
                             f"'{c}'{did_you_mean(c, known)}")
    pv = model.param_vector(params)
    x = np.concatenate([model.equilibrium(pv), np.zeros(model.n)]) if x0 is None else \
        model._vec(x0, 2 * model.n, "x0")
    inputs = {k: np.asarray(v, dtype=float) for k, v in (inputs or {}).items()}
    blank = Measurement("time", t, {c: t for c in channels}, inputs, "synthetic")
    clean, _ = _channels_from(model, blank, pv, measured_inputs(blank), linear, x)
    rng = np.random.default_rng(seed)
    noisy = {c: clean[c] + noise * np.std(clean[c]) * rng.normal(size=len(t)) for c in channels}
    data = Measurement("time", t, noisy, inputs, str(path) if path else "synthetic")
    if path is not None:
        cols = [t, *inputs.values(), *noisy.values()]
        np.savetxt(path, np.column_stack(cols), delimiter=",", comments="",
                   header=",".join(["t", *inputs, *noisy]))
    return data


def model_frfs(model, data: Measurement, params=None):
    from .analysis import frf
    lin = model.linearize(p=params)
    out = {}
    for name in data.channels:
        o, i = frf_channel(model, name, data.source)
        out[name] = frf(model, data.x, i, output_spec(model, o), lin=lin, p=params).response
    return out


# ----------------------------------------------------------------------------------------
# the comparison
# ----------------------------------------------------------------------------------------
def nrmse(model, data) -> float:
    """rms(model - data) / rms(data) (complex-safe)."""
    den = np.sqrt(np.mean(np.abs(data) ** 2))
    num = np.sqrt(np.mean(np.abs(model - data) ** 2))
    return float(num / den) if den > 0 else float("inf") if num > 0 else 0.0


def _windows(n, count):
    edges = np.linspace(0, n, count + 1).astype(int)
    return [(a, b) for a, b in zip(edges[:-1], edges[1:], strict=False) if b - a >= 2]


def _octave_bands(f_lo, f_hi):
    bands, lo = [], f_lo
    while lo < f_hi:
        hi = min(lo * 2, f_hi)
        bands.append((lo, hi))
        lo = hi
    return bands


@dataclass
class Comparison:
    """Model against measurement. ``error``: mean of the per-channel NRMSE."""
    kind: str
    x: np.ndarray
    data: dict
    model: dict
    per_channel: dict
    failures: list
    bands: list
    dependence: dict
    model_name: str = ""
    source: str = ""
    warnings: list = field(default_factory=list)   # e.g. a channel that looks like degrees

    @property
    def error(self) -> float:
        return float(np.mean([c["error"] for c in self.per_channel.values()]))

    def to_dict(self) -> dict:
        return {"model": self.model_name, "data": self.source, "kind": self.kind,
                "error": self.error, "per_channel": self.per_channel,
                "failures": self.failures, "bands": self.bands, "dependence": self.dependence,
                "warnings": list(self.warnings)}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def summary(self) -> str:
        lines = [f"{self.model_name} vs {Path(self.source).name}: mean NRMSE {self.error:.4f}"]
        lines += [f"  warning: {w}" for w in self.warnings]
        for name, c in self.per_channel.items():
            lines.append(f"  {name}: NRMSE {c['error']:.4f} (rms data {c['rms_data']:.4g}, "
                         f"rms residual {c['rms_residual']:.4g})")
            worst = [f for f in self.failures if f["channel"] == name][:2]
            for w in worst:
                unit = "s" if self.kind == "time" else "Hz"
                lines.append(f"    worst {w['start']:.4g}-{w['end']:.4g} {unit}: "
                             f"error {w['error']:.3f}")
            dep = self.dependence.get(name, {})
            if dep:
                lines.append("    " + dep["summary"])
        return "\n".join(lines)

    def plot(self, path=None, title=None):
        """Measurement and model overlaid per channel, residual beneath."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        names = list(self.per_channel)[:6]
        fig, axes = plt.subplots(2 * len(names), 1, figsize=(9, 3.0 * len(names) + 0.5),
                                 sharex=True, squeeze=False,
                                 gridspec_kw={"height_ratios": [2, 1] * len(names)})
        xl = "time (s)" if self.kind == "time" else "frequency (Hz)"
        for k, name in enumerate(names):
            a1, a2 = axes[2 * k][0], axes[2 * k + 1][0]
            d, m = self.data[name], self.model[name]
            if self.kind == "frequency":
                d, m = np.abs(d), np.abs(m)
            a1.plot(self.x, d, color="0.2", lw=1.2, label="measurement")
            a1.plot(self.x, m, color="C3", lw=1.0, label="model")
            a1.set_ylabel(name if self.kind == "time" else f"|{name}|", fontsize=8)
            a1.set_title(f"{name}: NRMSE {self.per_channel[name]['error']:.3f}", fontsize=9)
            a1.legend(fontsize=7, loc="upper right")
            a2.plot(self.x, np.abs(self.model[name] - self.data[name]) if self.kind == "frequency"
                    else self.model[name] - self.data[name], color="C0", lw=0.8)
            for w in [f for f in self.failures if f["channel"] == name][:2]:
                a1.axvspan(w["start"], w["end"], color="C3", alpha=0.08)
            a2.set_ylabel("residual", fontsize=8)
            for a in (a1, a2):
                a.grid(alpha=0.3)
                a.tick_params(labelsize=7)
        axes[-1][0].set_xlabel(xl)
        fig.suptitle(title or f"{self.model_name} vs {Path(self.source).name}: mean NRMSE "
                     f"{self.error:.3f}", fontsize=10)
        fig.tight_layout()
        if path:
            fig.savefig(path, dpi=110)
            plt.close(fig)
        return fig


def compare(model, data, params=None, linear=None, windows=10) -> Comparison:
    """Compare a compiled model with a measurement (a :class:`Measurement` or a CSV path)."""
    if not isinstance(data, Measurement):
        data = read_measurement(data, model)
    if data.kind == "time":
        sim, _ = simulate_channels(model, data, params, linear)
    else:
        sim = model_frfs(model, data, params)
    per, failures, bands, dep = {}, [], [], {}
    x = data.x
    for name, d in data.channels.items():
        m = sim[name]
        r = m - d
        rms_d = float(np.sqrt(np.mean(np.abs(d) ** 2)))
        per[name] = {"error": nrmse(m, d), "rms_data": rms_d,
                     "rms_residual": float(np.sqrt(np.mean(np.abs(r) ** 2)))}
        # worst windows: residual rms in the window relative to the channel's data rms
        win = []
        for a, b in _windows(len(x), windows):
            e = float(np.sqrt(np.mean(np.abs(r[a:b]) ** 2)) / rms_d) if rms_d > 0 else 0.0
            win.append({"channel": name, "start": float(x[a]), "end": float(x[b - 1]),
                        "error": e,
                        "data_rms": float(np.sqrt(np.mean(np.abs(d[a:b]) ** 2)))})
        win.sort(key=lambda w: -w["error"])
        failures += [{k: w[k] for k in ("channel", "start", "end", "error")} for w in win[:3]]
        if data.kind == "time":
            bands += _band_errors(name, x, d, m)
            dep[name] = _dependence(win, x)
    failures.sort(key=lambda w: -w["error"])
    hints = unit_hints(model, data, per, params, linear) if data.kind == "time" else []
    for h in hints:
        warnings.warn(h, stacklevel=2)
    return Comparison(data.kind, x, dict(data.channels), sim, per, failures, bands, dep,
                      model.name, data.source, hints)


DEGREE = 180.0 / np.pi


def unit_hints(model, data, per_channel, params=None, linear=None) -> list:
    """Sentences for angle channels that fit far better read as degrees: each angle channel
    the model misses (NRMSE > 0.3) is compared once more with its samples times pi/180; when
    that error is under a third of the first, the record was most likely written in degrees."""
    out = []
    for name, d in data.channels.items():
        first = per_channel.get(name, {}).get("error", 0.0)
        if name not in model.coordinates or not _is_angle(model, name) or not first > 0.3:
            continue
        scaled = Measurement(data.kind, data.x, {**data.channels, name: d / DEGREE},
                             data.inputs, data.source)
        try:
            sim, _ = simulate_channels(model, scaled, params, linear)
        except InputError:
            continue
        second = nrmse(sim[name], scaled.channels[name])
        if second < first / 3:
            out.append(f"channel '{name}' looks recorded in degrees: its error is {first:.3g} "
                       f"read as rad and {second:.3g} read as degrees (angles are rad: multiply "
                       "by pi/180)")
    return out


def _band_errors(name, t, d, m):
    dt = t[1] - t[0]
    D, R = np.fft.rfft(d - d.mean()), np.fft.rfft((m - d) - (m - d).mean())
    f = np.fft.rfftfreq(len(t), dt)
    f_lo = max(f[1], 1.0 / (t[-1] - t[0]))
    total = np.sum(np.abs(D) ** 2)
    out = []
    for lo, hi in _octave_bands(f_lo, f[-1]):
        sel = (f >= lo) & (f < hi)
        if not np.any(sel) or total == 0:
            continue
        out.append({"channel": name, "f_low": float(lo), "f_high": float(hi),
                    "residual_share": float(np.sum(np.abs(R[sel]) ** 2) / total),
                    "data_share": float(np.sum(np.abs(D[sel]) ** 2) / total)})
    return out


def _dependence(win, t):
    """How the windowed error depends on signal amplitude and on time."""
    win = sorted(win, key=lambda w: w["start"])
    amp = np.array([w["data_rms"] for w in win])
    err = np.array([w["error"] * 1.0 for w in win])
    res = err * 1.0
    mid = np.array([(w["start"] + w["end"]) / 2 for w in win])
    ok = (amp > 0) & (res > 0)
    slope_amp = float(np.polyfit(np.log(amp[ok]), np.log(res[ok]), 1)[0]) if ok.sum() >= 3 else 0.0
    slope_t = float(np.polyfit(mid, err, 1)[0] * (t[-1] - t[0])) if len(mid) >= 3 else 0.0
    parts = []
    if slope_amp > 1.3:
        parts.append(f"residual grows faster than the signal (exponent {slope_amp:.2f} vs "
                     "amplitude): an amplitude-dependent effect")
    elif slope_amp > 0.7:
        parts.append(f"residual proportional to the signal (exponent {slope_amp:.2f})")
    else:
        parts.append(f"residual not tied to amplitude (exponent {slope_amp:.2f})")
    if abs(slope_t) > 0.5 * max(err.mean(), 1e-12):
        parts.append(f"error {'grows' if slope_t > 0 else 'falls'} over the record "
                     f"({slope_t:+.3f} per record length)")
    return {"amplitude_exponent": slope_amp, "time_trend": slope_t, "summary": "; ".join(parts)}
