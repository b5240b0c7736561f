"""Least-squares fits of candidate parameters to a measurement: one fitter (a scan for the start,
then trust-region least squares) over a residual that is either the time-domain one (the
simulated channels against the samples, with the measured coordinates' initial state fitted
too) or the frequency-domain one (the model's transfer functions against the measured ones)."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ...errors import InputError
from ...simulation import known_state
from ..channels import (
    channels_from,
    measured_coordinates,
    measured_inputs,
    model_frfs,
    simulate_channels,
    stacked_residuals,
)
from ..files import RATE_SUFFIX
from .candidates import parameter_bounds
from .coarse import WINDOW_SHARE, coarse_record
from .sensors import DELAY, distort, model_parameters, split, tilted
from .uncertainty import Uncertainty, parameter_uncertainty

FAILURES = (InputError, ValueError, np.linalg.LinAlgError)   # an unstable or failed trial

# The fits' integration tolerance: a relative error of 1e-6 is a thousandth of a 0.1 % noise
# level, and 1.3x cheaper than simulate's 1e-8 (3-DOF chain, 60,000 samples at 1 kHz)
FIT_RTOL = 1e-6
# Least-squares stopping tolerances: the errors compared are NRMSEs of 1e-3 and more, and with
# scipy's 1e-8 a refit took 24 Jacobians where 12 reach the same error to 1e-7
LSQ_TOL = 1e-6
POLISH_NFEV = 4              # evaluations of the whole-record least squares after a coarse fit


def threaded_jacobian(fun, diff_step, lo, hi, pool):
    """A forward-difference Jacobian of ``fun`` for scipy's least_squares, its columns
    evaluated two at a time: the simulations run in C with the GIL released, so the two
    cores work at once. Steps as least_squares' own 2-point scheme (relative, reversed at an
    upper bound); f(x) is reused from the call least_squares made just before."""
    last = {}

    def f(z):
        r = fun(z)
        last["z"], last["r"] = z.copy(), r
        return r

    def jac(z):
        r0 = last["r"] if "z" in last and np.array_equal(last["z"], z) else fun(z)
        h = diff_step * np.where(z >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(z))
        h = np.where(z + h > hi, -np.abs(h), h)

        def column(j):
            zj = z.copy()
            zj[j] += h[j]
            return (fun(zj) - r0) / h[j]
        return np.column_stack(list(pool.map(column, range(len(z)))))
    return f, jac


def mean_error(r, data):
    """Mean over channels of the NRMSE, from a stacked residual (time: one block a channel;
    frequency: real then imaginary block a channel)."""
    n = len(next(iter(data.channels.values())))
    parts = r.reshape(len(data.channels), -1)
    return float(np.mean(np.sqrt(np.sum(parts ** 2, axis=1) / n)))


class TimeResidual:
    """Time-domain data: the simulated channels minus the measured ones (each scaled by the
    data's rms), from an initial state whose measured coordinates are fitted as well; the
    Jacobian of a fit by forward differences of simulations, two at a time."""
    staged = True    # new parameters first, then together with the uncertain ones
    threaded = True
    # relative finite-difference step of the (O(1)-scaled) fit variables: large enough that
    # integration error does not swamp the difference (a measured input, interpolated
    # linearly, kinks at every sample: with 1e-5 a cubic-spring fit stalled at 13x the noise)
    diff_step = 1e-3

    def __init__(self, data, rtol=FIT_RTOL, x0=None, fit_x0=True):
        self.data, self.rtol = data, rtol
        self.x0_given, self.fit_x0 = dict(x0 or {}), fit_x0   # known initial values by name
        self._indices = {}
        self.n_res = sum(len(v) for v in data.channels.values())
        self.inputs = measured_inputs(data)
        self.x_start = None      # initial state refined on the baseline
        self.x_data = None       # initial state from the data alone: what the scans start from
        self.motion = None       # the baseline's coordinates (samples x n)
        self.simulations = 0
        self.map_ = map          # how independent simulations run (a Fitter's pool: two at once)
        # during a scan a trial the fast integrators cannot solve counts as failed: an extreme
        # trial (a drag ten times critical) sent the exponential integrator to LSODA, 30 s a
        # trial on 30,000 samples, for a start no fit would take
        self.scanning = False
        self.groups = None       # channel -> group, for the sensor delays by group

    def _state_indices(self, model):
        """(taken from a given state, moved by a fit) state indices, once per coordinate
        list: the residual asks on every trial."""
        key = tuple(model.coordinates)
        if key not in self._indices:
            measured = [i for i, *_ in measured_coordinates(model, self.data)]
            known = known_state(model, self.x0_given)
            taken = sorted(set(measured + [model.n + i for i in measured]) | set(known))
            moved = [j for j in taken if j not in known] if self.fit_x0 else []
            self._indices[key] = (taken, moved)
        return self._indices[key]

    def indices(self, model):
        """State indices taken from a given initial state: the measured coordinates' (by
        position or by rate) and their rates', and the known values'."""
        return self._state_indices(model)[0]

    def fitted(self, model):
        """State indices a fit moves: the measured ones not given as known (none with
        ``fit_x0=False``)."""
        return self._state_indices(model)[1]

    def start_state(self, model, pv, x):
        """x with the coordinates it does not give (the unmeasured ones) at rest at the
        equilibrium of the parameter vector ``pv``: the state a simulation starts from."""
        idx = self.indices(model)
        if len(idx) == model.n * 2:
            return np.array(x, dtype=float)
        eq = np.concatenate([model.equilibrium(pv), np.zeros(model.n)])
        eq[idx] = np.asarray(x)[idx]
        return eq

    def residual(self, model, params, linear, x0=None):
        """(stacked residual, channel samples) from x0 (default: the refined start); the
        channels as the sensors read them when ``params`` hold sensor parameters."""
        params, sensor = split(params)
        pv = model.param_vector(params)
        x = self.start_state(model, pv, self.x_start if x0 is None else x0)
        self.simulations += 1   # (not a trial whose equilibrium failed)
        vectors = {} if tilted(sensor) else None
        sim, _ = channels_from(model, self.data, pv, self.inputs, linear, x, self.rtol,
                               vectors, lsoda=not self.scanning)
        sim = distort(sim, sensor, self.data, vectors, self.groups)
        return stacked_residuals(sim, self.data), sim

    def vectors(self, model, params, linear, x0=None) -> dict:
        """Each accelerometer channel's three ground components at ``params`` from ``x0``
        (samples x 3): what a misaligned sensor reads from."""
        pv = model.param_vector(model_parameters(params))
        x = self.start_state(model, pv, self.x_start if x0 is None else x0)
        out = {}
        channels_from(model, self.data, pv, self.inputs, linear, x, self.rtol, out)
        return out

    def start(self, model, params, linear):
        """The initial state from the data alone (a local quadratic through the first samples,
        model-independent: what the scans start from) and refined on the baseline
        (Gauss-Newton on the whole record, which a wrong model biases)."""
        params = model_parameters(params)
        _, res = simulate_channels(model, self.data, params, linear, fit_initial=False,
                                   x0=self.x0_given)
        self.x_data = np.concatenate([res.q[0], res.u[0]])
        sim, res = simulate_channels(model, self.data, params, linear,
                                     fit_initial=self.fit_x0, x0=self.x0_given, rtol=self.rtol,
                                     map_=self.map_)
        self.x_start = np.concatenate([res.q[0], res.u[0]])
        self.motion = res.q
        return sim

    def scan_points(self, fresh):
        """A parameter that shifts a frequency (cubic spring, gravity) has narrow basins:
        17 points over four decades; a damper or friction level only changes the decay, whose
        error is smooth in it: 9 points."""
        return 17 if any(n.startswith(("k3_", "g_", "dk_", "gap_", DELAY))
                         for n in fresh) else 9

    def initial_state(self, model, params, linear, sq):
        """The initial state, refined again at ``params`` (the scan's start): the baseline's (a
        wrong model's) estimate can leave the least squares in a worse local minimum. The best
        (by ``sq``) of the baseline's, the data's and the refined one."""
        tries = [self.x_start, self.x_data]
        if not self.fit_x0:
            return self.x_start.copy()
        try:
            with np.errstate(all="ignore"):
                _, res0 = simulate_channels(model, self.data, model_parameters(params), linear,
                                            fit_initial=True,
                                            x0=self.x0_given, rtol=self.rtol,
                                            map_=self.map_)
            tries.append(np.concatenate([res0.q[0], res0.u[0]]))
        except FAILURES:
            pass
        return min(tries, key=lambda x: sq(model, params, linear, x)).copy()

    def state_scales(self, model, idx):
        """Initial-state steps in units of the measured signal (positions) and of its rate: a
        scale from the start value itself made the finite-difference step of a rate that
        starts near zero fall below the integrator's tolerance (a useless Jacobian column)."""
        data = self.data
        dt = float(data.x[1] - data.x[0])
        scale = []
        for i in idx:
            coord = model.coordinates[i % model.n]
            if coord in data.channels:
                sig = np.real(data.channels[coord])
                scale.append(max(np.std(sig) if i < model.n else
                                 np.std(np.gradient(sig, dt)), 1e-9))
            else:       # only its rate measured: the rate's spread, and that of its integral
                rate = np.real(data.channels[coord + RATE_SUFFIX])
                scale.append(max(np.std(rate) if i >= model.n else
                                 np.std(np.cumsum(rate) * dt), 1e-9))
        return np.array(scale)


class FrequencyResidual:
    """Frequency-domain data: the model's transfer functions (from its linearisation about
    the equilibrium) minus the measured ones, real and imaginary parts, each channel scaled by
    its rms magnitude. There is no initial state to fit; the Jacobian is scipy's own."""
    staged = False
    threaded = False
    diff_step = 1e-6

    def __init__(self, data):
        self.data = data
        self.n_res = 2 * sum(len(v) for v in data.channels.values())
        self.x_start = self.x_data = self.motion = None
        self.simulations = 0
        self.groups = None

    def residual(self, model, params, linear=True, x0=None):
        """(stacked residual, channel transfer functions); ``linear`` and ``x0`` unused."""
        self.simulations += 1
        params, sensor = split(params)
        sim = distort(model_frfs(model, self.data, params), sensor, self.data,
                      groups=self.groups)
        parts = []
        for name, d in self.data.channels.items():
            sc = np.sqrt(np.mean(np.abs(d) ** 2)) or 1.0
            r = (sim[name] - d) / sc
            parts += [r.real, r.imag]
        return np.concatenate(parts), sim

    def start(self, model, params, linear):
        return None

    def scan_points(self, fresh):
        return 17   # a resonance-shifting parameter has narrow basins

    def initial_state(self, model, params, linear, sq):
        return None

    def indices(self, model):
        return []

    def fitted(self, model):
        return []

    def state_scales(self, model, idx):
        return np.array([])


class Fitter:
    """Least-squares fits of parameters (and, for time-domain data, the measured coordinates'
    initial state) to a measurement.

    ``x0``: known initial values {coordinate: q, <coordinate>_rate: u} (SI units), used as
    given; ``fit_x0=False`` fits no initial value at all. An oversampled record is fitted in
    two levels: the scans and least-squares iterations on
    :func:`coarse_record`'s decimation, then a few least-squares steps (``polish``) on the
    whole record at full rate; every fit returns the whole record's residual."""

    def __init__(self, data, max_nfev, x0=None, fit_x0=True, free=False):
        self.data, self.max_nfev = data, max_nfev
        self.decimation, self.window = 1, len(data.x)
        self.unpolished = 0   # coarse fits not polished (see run's polish_below)
        self.x0_given, self.fit_x0 = dict(x0 or {}), fit_x0
        self.pool = ThreadPoolExecutor(max_workers=2)   # Jacobian columns, two at a time
        if data.kind == "frequency":
            if x0:
                raise InputError(f"{data.source}: x0 does not apply to frequency-domain data "
                                 "(a transfer function has no initial state)")
            self.full = self.kind = FrequencyResidual(data)
            return
        coarse, self.decimation, self.window = coarse_record(data, free)
        self.full = TimeResidual(data, x0=x0, fit_x0=fit_x0)
        self.kind = self.full if coarse is data else TimeResidual(coarse, x0=x0, fit_x0=fit_x0)
        self.full.map_ = self.kind.map_ = self.pool.map

    @property
    def simulations(self):
        """How many simulations (or transfer-function evaluations) the fits ran."""
        return self.kind.simulations + (self.full.simulations if self.full is not self.kind
                                        else 0)

    @property
    def x_start(self):
        """The initial state refined on the baseline (None for frequency data)."""
        return self.full.x_start

    @property
    def motion(self):
        """The baseline's coordinates, samples x n (None for frequency data)."""
        return self.full.motion

    def describe(self) -> str:
        """How the fits use the record (a note), or "" when they fit it whole."""
        if self.decimation == 1 and self.window == len(self.data.x):
            return ""
        skipped = (f" ({self.unpolished} whose coarse optimum did not beat the refit on the "
                   "whole record, or came out at more than twice the best candidate's error, "
                   "were not: their errors are those of their coarse optimum)"
                   if self.unpolished else "")
        where = "the scans and least-squares iterations ran on "
        if self.window < len(self.data.x):
            t = self.data.x
            where += (f"the first {t[self.window - 1] - t[0]:.3g} s of the "
                      f"{t[-1] - t[0]:.3g} s record ({100 * WINDOW_SHARE:.0f} % of the "
                      "response's energy above the noise), ")
        where += (f"every {self.decimation}th sample (inputs low-passed)" if self.decimation > 1
                  else "every sample")
        return (f"{where}, each fit then a few steps on the whole record{skipped}; every "
                "error reported is on the whole record at full rate")

    def start(self, model, params, linear):
        """Initial states from the data and the baseline (time-domain data), estimated on the
        coarse record (the same initial time)."""
        out = self.kind.start(model, params, linear)
        if self.full is not self.kind:
            self.full.x_start, self.full.x_data, self.full.motion = \
                self.kind.x_start, self.kind.x_data, self.kind.motion
        return out

    def residual(self, model, params, linear, x0=None, whole=False):
        """(stacked residual, channel samples) of the model at ``params`` from ``x0``, on the
        coarse record, or on the whole one (``whole``)."""
        return (self.full if whole else self.kind).residual(model, params, linear, x0)

    def close(self):
        self.pool.shutdown(wait=False)

    def sq(self, model, params, linear, x0=None):
        """The sum of squares of the (coarse) residual; inf for an unstable trial (e.g. a
        negative cubic spring)."""
        with np.errstate(all="ignore"):
            try:
                r = self.residual(model, params, linear, x0)[0]
            except FAILURES:
                return np.inf
        e = float(np.sum(r ** 2))
        return e if np.isfinite(e) else np.inf

    def scan(self, model, fresh, fixed, linear, scales):
        """The error is far from convex in a parameter that shifts a frequency: the best point
        of a log-spaced scan of the new parameters ``fresh`` (all together, in units of their
        probe scales; both signs for a cubic spring). Returns (start, whether they change the
        residual at all)."""
        x_scan = self.kind.x_data
        # both signs for a parameter that takes either (a cubic spring, a sensor's delay,
        # gain or offset)
        signs = (1.0, -1.0) if any(parameter_bounds(n)[0] < 0 for n in fresh) else (1.0,)
        trials = [dict(fixed)]
        for sign in signs:
            for mult in np.logspace(-3, 1, self.kind.scan_points(fresh)):
                trials.append({**fixed, **{n: (sign if parameter_bounds(n)[0] < 0 else 1.0) *
                                                 mult * scales[n] for n in fresh}})
        # two at a time: the simulations run in C with the GIL released
        self.kind.scanning = True
        try:
            errors = list(self.pool.map(lambda p: self.sq(model, p, linear, x_scan), trials))
        finally:
            self.kind.scanning = False
        e_start = errors[0]
        changed = any(abs(e - e_start) > 1e-9 * e_start for e in errors[1:])
        best = min(range(len(trials)), key=lambda k: (errors[k], k))   # the first of equals
        return trials[best], changed

    def least_squares(self, fun, z0, lo, hi, max_nfev=None):
        """scipy's trust-region least squares from ``z0`` within (lo, hi)."""
        from scipy.optimize import least_squares
        max_nfev = max_nfev or self.max_nfev
        tol = {"ftol": LSQ_TOL, "xtol": LSQ_TOL, "x_scale": "jac"}
        if self.kind.threaded:
            f, j = threaded_jacobian(fun, self.kind.diff_step, lo, hi, self.pool)
            out = least_squares(f, z0, jac=j, bounds=(lo, hi), max_nfev=max_nfev,
                                method="trf", **tol)
        else:
            out = least_squares(fun, z0, bounds=(lo, hi), method="trf",
                                diff_step=self.kind.diff_step, max_nfev=max_nfev, **tol)
        self.last = out     # its Jacobian at the optimum: the parameters' uncertainty
        return out.x

    def _problem(self, kind, model, names, fixed, logs, scales, x_start):
        """(unpack, z0, lo, hi) of a fit of ``names`` and ``kind``'s initial-state indices
        from ``x_start`` (None: no state fitted)."""
        idx = kind.fitted(model) if x_start is not None else []
        ic_scale = kind.state_scales(model, idx)
        n_p = len(names)

        def unpack(z):
            p = dict(fixed)
            for n, v in zip(names, z, strict=False):
                p[n] = float(np.exp(min(v, 700.0))) if n in logs else float(v) * scales[n]
            if x_start is None:
                return p, None
            x0 = x_start.copy()
            x0[idx] = x_start[idx] + z[n_p:] * ic_scale
            return p, x0
        z0 = np.array([np.log(fixed[n]) if n in logs else fixed[n] / scales[n] for n in names] +
                      [0.0] * len(idx))
        lo = np.array([-np.inf if n in logs else parameter_bounds(n)[0] for n in names] +
                      [-np.inf] * len(idx))
        hi = np.array([np.inf if n in logs else parameter_bounds(n)[1] for n in names] +
                      [np.inf] * len(idx))
        return unpack, np.clip(z0, lo, hi), lo, hi

    def _residual_of(self, kind, model, linear, unpack):
        def res(z):
            p, x0 = unpack(z)
            with np.errstate(all="ignore"):
                try:
                    r = kind.residual(model, p, linear, x0)[0]
                except FAILURES:
                    r = np.full(kind.n_res, 1e3)
            return np.where(np.isfinite(r), r, 1e3)
        return res

    def run(self, model, names, fixed, linear, logs, scales, polish=True, polish_below=None):
        """Fit ``names`` (log scale for the uncertain parameters in ``logs``, the others in
        units of their probe scale ``scales``) and the measured initial state; returns (params,
        residual, channel samples, x0) -- the residual and samples of the whole record -- or
        None when the new parameters change none of the channels (nothing to fit). A coarse
        fit is polished on the whole record only if its error there is below ``polish_below``
        (None: always; the search passes the null's error, or twice the best candidate's when
        lower): a few full-rate Jacobians would not change what such a fit is judged to be."""
        fixed = dict(fixed)
        fresh = [n for n in names if n not in logs]
        if fresh:
            fixed, changed = self.scan(model, fresh, fixed, linear, scales)
            if not changed:   # the new parameters do not touch the measured channels
                return None
        kind = self.kind
        x_start = kind.initial_state(model, fixed, linear, self.sq)
        unpack, z0, lo, hi = self._problem(kind, model, names, fixed, logs, scales, x_start)
        res = self._residual_of(kind, model, linear, unpack)
        n_p = len(names)
        if kind.staged and fresh and len(fresh) < len(names):
            # stage 1: the new parameters (and the initial state) alone, so an uncertain
            # stiffness cannot absorb (badly) what a missing effect explains; stage 2 frees all
            sel = [names.index(n) for n in fresh] + list(range(n_p, len(z0)))

            def res1(zs):
                z = z0.copy()
                z[sel] = zs
                return res(z)
            z0[sel] = self.least_squares(res1, z0[sel], lo[sel], hi[sel])
        self.last = None
        z = self.least_squares(res, z0, lo, hi) if len(z0) else z0
        p, x0 = unpack(z)
        whole = None
        if kind is not self.full:
            p, x0, whole = self.finish(model, names, p, x0, linear, logs, scales, polish,
                                       polish_below)
        sure = self.uncertainty(names, p, logs, scales)
        for n in sure.blind or []:
            # no channel sees it, so the least squares had no gradient in it and let it drift
            # (a damper the record cannot see went to 1e304): it keeps its start value
            p[n] = fixed[n]
        if whole is None or sure.blind:
            whole = self.full.residual(model, p, linear, x0)
        r, sim = whole
        return p, r, sim, x0, sure

    def uncertainty(self, names, p, logs, scales) -> Uncertainty:
        """The fitted parameters' standard errors and 95 % intervals from the last least
        squares' Jacobian at its optimum (see :func:`parameter_uncertainty`)."""
        last = self.last
        if last is None or not names:
            return Uncertainty({}, [])
        blocks = len(self.data.channels) * (2 if self.data.kind == "frequency" else 1)
        return parameter_uncertainty(np.asarray(last.jac), np.asarray(last.fun), last.x,
                                     names, p, logs, scales, self.kind.diff_step, blocks)

    def finish(self, model, names, p, x0, linear, logs, scales, polish=True,
               polish_below=None):
        """A coarse fit's end on the whole record: with ``polish`` (and, given
        ``polish_below``, a whole-record error below it) a few least-squares steps of the
        parameters and the initial state on the whole record at full rate. Returns
        (params, x0, the whole record's (residual, channels) at them when it was computed to
        decide against the polish, else None)."""
        x0 = self.full.start_state(model, model.param_vector(model_parameters(p)),
                                   x0 if x0 is not None else self.full.x_start)
        if not polish or not (names or self.full.fitted(model)):
            return p, x0, None
        if polish_below is not None:
            whole, e = None, np.inf
            with np.errstate(all="ignore"):
                try:
                    whole = self.full.residual(model, p, linear, x0)
                    e = mean_error(whole[0], self.data)
                except FAILURES:
                    pass
            if not e < polish_below:
                self.unpolished += 1
                return p, x0, whole
        unpack, z0, lo, hi = self._problem(self.full, model, names, p, logs, scales, x0)
        res = self._residual_of(self.full, model, linear, unpack)
        return (*unpack(self.least_squares(res, z0, lo, hi, POLISH_NFEV)), None)
