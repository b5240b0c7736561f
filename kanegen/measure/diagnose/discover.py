"""Discovery when the catalogue fails: the form of a missing generalized force at the coordinates
where the residual points, from a library of terms in that coordinate's deflection x = q - q0
and rate u (q0 its equilibrium at the refit), chosen sparsely.

The library (force = sum of coefficient x term, N or N m; each coefficient any sign):

  u        a viscous damper          x        a linear spring
  |u| u    drag (velocity squared)   x^3      a cubic spring
  tanh(u/v) Coulomb friction          |x| x    a quadratic (one-sided) spring
  u^3      a cubic damper            x^2 u    a deflection-dependent damper

(``v``: 20 % of the coordinate's rms speed, the smoothing of the friction candidate). The
terms enter the model file as a ``[[generalized_force]]`` element whose coefficients are
parameters at zero. Sparsity by sequentially thresholded least squares: from all terms, each
step dropping the one with the smallest |coefficient| / standard error, down to one term, the
set kept the smallest whose held-out error is within HELD_OUT_SLACK of the best. With every
coordinate measured by position the path is a linear regression on the generalized force the
model lacks along the measured motion (:func:`missing_force`), cross-validated on FOLDS
windows of the record -- no simulation; otherwise each set is an output-error fit of the first
TRAIN share of the record (any channel works: accelerometers, points, rates), judged on the
held-out rest. The chosen set is then fitted on the whole record by the ordinary output-error
fit of diagnose, and each term's share is the part of the discovered force's gain that setting
it to zero loses. pysindy does the regression part for a record with every state measured, but
pulls in scikit-learn and knows nothing of the output-error fit that judges the terms here, so
the thresholding is these few lines over the existing least squares.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ...loader import load
from ...model import Model
from ...model.edits import add_generalized_force, set_parameter, set_parameters
from ...model.writer import to_toml
from ..files import Measurement
from .candidates import PER_DOF, SMOOTHING_SHARE, cached_model_file, free_dofs, located_at
from .coarse import content_frequency
from .fit import FAILURES, Fitter, mean_error
from .locate import screen_coordinates
from .sensors import model_parameters

# term key -> (model-file expression in x, u and the smoothing speed v; numpy form; power of
# x and of u: the coefficient's unit is force / (x^a u^b))
TERMS = {
    "u": ("u", lambda x, u, v: u, (0, 1)),
    "absu_u": ("abs(u)*u", lambda x, u, v: np.abs(u) * u, (0, 2)),
    "sign_u": ("tanh(u/V)", lambda x, u, v: np.tanh(u / v), (0, 0)),
    "u3": ("u**3", lambda x, u, v: u ** 3, (0, 3)),
    "x": ("X", lambda x, u, v: x, (1, 0)),
    "x3": ("X**3", lambda x, u, v: x ** 3, (3, 0)),
    "absx_x": ("abs(X)*X", lambda x, u, v: np.abs(x) * x, (2, 0)),
    "x2u": ("X**2*u", lambda x, u, v: x ** 2 * u, (2, 1)),
}
# how each term is shown ({x}: the deflection, {u}: the rate, {v}: the smoothing speed)
SHOWN = {"u": "{u}", "absu_u": "|{u}| {u}", "sign_u": "tanh({u} / {v})", "u3": "{u}^3",
         "x": "{x}", "x3": "{x}^3", "absx_x": "|{x}| {x}", "x2u": "{x}^2 {u}"}
MAX_LIBRARY = 6        # coordinates the library is built at (the most telling of larger models)
TRAIN = 0.7            # share of the record the path is fitted on; the rest is held out
HELD_OUT_SLACK = 0.05  # a smaller term set is kept while its held-out error is within this
MAX_COORDINATES = 2    # coordinates a discovery looks at (the most telling)
PREFIX = "discovered_"   # coefficient names: discovered_<coordinate>_<term>


def coefficient_name(coord, term) -> str:
    return f"{PREFIX}{coord}_{term}"


def coefficient_unit(term, kind) -> str:
    """The unit of a term's coefficient at a translation (kind 't') or a rotation ('r')."""
    force, length, rate = ("N", "m", "m/s") if kind == "t" else ("N m", "rad", "rad/s")
    a, b = TERMS[term][2]
    den = [f"{length}^{a}" if a > 1 else length] * (a > 0) + \
        [f"({rate})^{b}" if b > 1 else rate] * (b > 0)
    return force + ("/(" + " ".join(den) + ")" if len(den) > 1 else f"/{den[0]}" if den else "")


def force_expression(coord, terms, q0, speed) -> str:
    """The model-file expression of the force sum of ``terms`` at a coordinate: x = q - q0,
    the coefficients by name."""
    x = f"(q - {q0!r})" if q0 else "q"
    parts = []
    for t in terms:
        e = TERMS[t][0].replace("X", x).replace("V", repr(float(speed)))
        parts.append(f"{coefficient_name(coord, t)}*{e}")
    return " + ".join(parts)


@dataclass
class Discovery:
    """A discovered generalized force: at ``coordinates``, the chosen ``terms`` [{coordinate,
    term, expression, parameter, coefficient, unit, standard_error, interval_95, share}]
    (ranked by share), the mean NRMSE with it on the whole record (``error``) against the
    closest fit before it (``error_before``), and the thresholding ``path`` [{terms,
    held_out_error}] it was chosen from."""
    coordinates: list
    terms: list
    error: float
    error_before: float
    path: list = field(default_factory=list)
    expressions: dict = field(default_factory=dict)    # coordinate -> model-file expression
    parameters: dict = field(default_factory=dict)     # name -> fitted coefficient
    refitted: dict = field(default_factory=dict)
    model: dict = field(default_factory=dict, repr=False)   # channel -> samples with it
    x0: object = field(default=None, repr=False)

    def to_dict(self):
        return {"coordinates": self.coordinates, "terms": self.terms, "error": self.error,
                "error_before": self.error_before, "path": self.path,
                "expressions": self.expressions, "refitted": self.refitted}

    def sentence(self) -> str:
        shown = ", ".join(f"{t['coefficient']:+.4g} {t['expression']} ({t['coordinate']}, "
                          f"{100 * t['share']:.0f} %)" for t in self.terms)
        return (f"discovered at {', '.join(self.coordinates)}: a generalized force {shown}; "
                f"error {self.error_before:.4g} -> {self.error:.4g}")


FOLDS = 5    # contiguous windows of the record the regression is cross-validated on


def measured_states(model, data):
    """(t, q, u, u') along the measured motion when every coordinate is measured by position:
    local cubic (Savitzky-Golay) smoothing and derivatives over a sixteenth of the record's
    shortest period (at least 7 samples): over a quarter period a cubic bends the second
    derivative of an oscillation by some per cent, which the regression then read as extra
    terms; None otherwise."""
    from scipy.signal import savgol_filter
    if data.kind != "time" or not all(c in data.channels for c in model.coordinates):
        return None
    t = np.asarray(data.x, dtype=float)
    dt = float(t[1] - t[0])
    top = content_frequency(data)
    w = int(max(7, min(len(t) // 4, 1.0 / (16 * max(top, 1e-9) * dt))))
    w += 1 - w % 2
    if len(t) < 3 * w:
        return None
    cols = [np.real(np.asarray(data.channels[c], dtype=float)) for c in model.coordinates]
    Q, U, A = (np.column_stack([savgol_filter(x, w, 3, deriv=k, delta=dt) for x in cols])
               for k in (0, 1, 2))
    keep = slice(w, len(t) - w)     # the filter's ends are one-sided
    return t[keep], Q[keep], U[keep], A[keep]


def missing_force(model, data, params, linear, t, Q, U, A):
    """The generalized force (N or N m per coordinate) the model lacks along a measured motion
    (q, u, u'): M(q) u' - F(q, u, t), with the small-motion equations when ``linear`` (and the
    joint laws in full, as simulated)."""
    from ..channels import linear_forcing, measured_inputs
    pv = model.param_vector(params)
    inputs = measured_inputs(data)
    if inputs is not None:    # the inputs on the trimmed grid
        inputs = type(inputs)(t, {k: np.interp(t, data.x, np.asarray(v, dtype=float))
                                  for k, v in data.inputs.items()})
    if linear:
        lin = model.linearize(p=pv)
        return A @ lin.M.T - linear_forcing(model, lin, t, Q, U, pv, inputs)
    dA = A - model.accelerations(t, Q, U, pv, inputs)
    return np.array([model.mass_matrix(q, pv, tt) @ d for q, tt, d in zip(Q, t, dA,
                                                                           strict=True)])


def threshold_path(Theta, r, folds=FOLDS):
    """Sequentially thresholded least squares of r on the columns of Theta: from all columns
    down to one, each step dropping the column of the smallest |t| statistic. Returns
    [(active column indices, cross-validated relative error, explained share, coefficients)]
    -- the error of each set over ``folds`` contiguous windows (fitted on the others)."""
    n, k = Theta.shape
    norm = np.sqrt(np.mean(Theta ** 2, axis=0))
    norm = np.where(norm > 0, norm, 1.0)
    X = Theta / norm
    rr = float(r @ r) or 1.0
    edges = np.linspace(0, n, folds + 1).astype(int)
    path, active = [], list(range(k))
    while active:
        Xa = X[:, active]
        coef, *_ = np.linalg.lstsq(Xa, r, rcond=None)
        res = r - Xa @ coef
        explained = 1.0 - float(res @ res) / rr
        cv = 0.0
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            train = np.r_[0:a, b:n]
            c_k, *_ = np.linalg.lstsq(Xa[train], r[train], rcond=None)
            e = r[a:b] - Xa[a:b] @ c_k
            cv += float(e @ e)
        path.append((list(active), cv / rr, explained, list(coef / norm[active])))
        if len(active) == 1:
            break
        s2 = float(res @ res) / max(n - len(active), 1)
        cov = s2 * np.linalg.pinv(Xa.T @ Xa)
        tstat = np.abs(coef) / np.sqrt(np.maximum(np.diag(cov), 1e-300))
        active.pop(int(np.argmin(tstat)))
    return path


def with_discovery(data: dict, found: Discovery, kinds) -> dict:
    """A model dictionary with the discovered force written in: one ``[[generalized_force]]``
    a coordinate (``discovered_force_<coordinate>``) and its coefficients as parameters with
    their fitted values and units; the uncertain parameters refitted with it set too.
    ``kinds``: coordinate -> 't' or 'r'."""
    model = Model.from_dict(copy.deepcopy(data))
    values = {}
    for t in found.terms:
        values[t["parameter"]] = (t["coefficient"], coefficient_unit(t["term"],
                                                                     kinds[t["coordinate"]]),
                                  f"discovered force: {t['expression']}")
    model = set_parameters(model, values)
    for k, v in found.refitted.items():
        model = set_parameter(model, k, float(v))
    for c, expr in found.expressions.items():
        model = add_generalized_force(model, f"discovered_force_{c}", c, expr,
                                      "found by kanegen diagnose from a library of terms")
    return model.to_dict()


def _slice(data, stop):
    return Measurement(data.kind, data.x[:stop], {k: np.asarray(v)[:stop] for k, v in
                                                  data.channels.items()},
                       {k: np.asarray(v)[:stop] for k, v in data.inputs.items()}, data.source)


class Discoverer:
    """The discovery step of one diagnosis, on its :class:`~.search.Search` (the refit, the
    fitter, the data, the build folder)."""

    def __init__(self, search, original: dict, folder, name):
        self.search, self.original, self.folder, self.name = search, original, folder, name
        self.kinds = {c: k for _, c, k in free_dofs(original)}

    def telling_coordinates(self) -> list:
        """The free coordinates the library is built at: all of them on a small model; on a
        larger one (more than MAX_LIBRARY) those where the per-coordinate candidates were
        located, then the others in the model's order."""
        s = self.search
        coords = [c for c in self.kinds if c in s.model.coordinates]
        if len(coords) <= MAX_LIBRARY:
            return coords
        first = [located_at(n) for e in PER_DOF for n in s.active.get(e, [])
                 if e in s.located]
        return list(dict.fromkeys([c for c in first if c in coords] + coords))[:MAX_LIBRARY]

    # -- the model with every library term at the coordinates, coefficients at zero ---------
    def library_model(self, coords, q0, speeds):
        model = Model.from_dict(copy.deepcopy(self.search.variants.superset))
        params = {}
        for c in coords:
            model = add_generalized_force(model, f"discovered_force_{c}", c,
                                          force_expression(c, TERMS, q0[c], speeds[c]))
            params.update({coefficient_name(c, t): (0.0, coefficient_unit(t, self.kinds[c]),
                                                    f"discovered force: {TERMS[t][0]}")
                           for t in TERMS})
        model = set_parameters(model, params)
        data = model.to_dict()
        data["name"] = f"{self.name}_discovery"
        return load(cached_model_file(self.folder, data["name"], to_toml(data)))

    def scales(self, model, coords, q0, speeds):
        """Probe scale of each coefficient: the force of the coordinate's own spring at its
        rms deflection (k q_rms; a critically damped oscillator's scale without one) over the
        term's rms along the baseline's motion."""
        s = self.search
        motion, t = s.fitter.motion, s.fitter.kind.data.x
        lin = model.linearize(p=model_parameters(s.base_p))
        out = {}
        for c in coords:
            i = model.coordinates.index(c)
            x = motion[:, i] - q0[c]
            u = np.gradient(motion[:, i], t)
            k = float(lin.K[i, i]) if lin.K[i, i] > 0 else float(lin.M[i, i]) * (2 * np.pi) ** 2
            force = k * max(float(np.sqrt(np.mean(x ** 2))), 1e-9)
            for term, (_, f, _) in TERMS.items():
                rms = float(np.sqrt(np.mean(f(x, u, speeds[c]) ** 2)))
                out[coefficient_name(c, term)] = force / rms if rms > 0 else force
        return out

    def locate(self, model, coords, scales):
        """The coordinates where a generalized force tells most: the score test of each
        coordinate's damper, drag, friction and cubic-spring terms at the refit."""
        s = self.search
        probe = [coefficient_name(c, t) for c in coords for t in ("u", "absu_u", "sign_u",
                                                                   "x3")]
        p = {**s.ref_p, **{n: 0.0 for n in probe}}
        keep, _, _ = screen_coordinates(s.fitter, model, probe, p, s.ref_x, s.linear_base,
                                        scales, s.uncertain, s.fitter.pool)
        out = []
        for n in keep:
            c = next(cc for cc in coords if n.startswith(f"{PREFIX}{cc}_"))
            if c not in out:
                out.append(c)
        return out[:MAX_COORDINATES]

    def run(self, before, notes) -> Discovery | None:
        """The discovered force, or None (no free coordinate, or every fit failed);
        ``before``: the error of the closest fit so far (what the discovery must beat)."""
        s = self.search
        coords = self.telling_coordinates()
        if not coords or s.fitter.motion is None or s.data.kind != "time":
            return None
        q_eq = s.model.equilibrium(model_parameters(s.ref_p))
        q0 = {c: float(q_eq[s.model.coordinates.index(c)]) for c in coords}
        t = s.fitter.kind.data.x
        speeds = {}
        for c in coords:
            u = np.gradient(s.fitter.motion[:, s.model.coordinates.index(c)], t)
            speeds[c] = max(SMOOTHING_SHARE * float(np.sqrt(np.mean(u ** 2))), 1e-9)
        model = self.library_model(coords, q0, speeds)
        scales = self.scales(model, coords, q0, speeds)
        base = {**s.ref_p, **{coefficient_name(c, term): 0.0 for c in coords
                              for term in TERMS}}
        states = measured_states(s.model, s.data)
        if states is not None:
            # every coordinate measured: the terms chosen by a linear regression on the
            # generalized force the model lacks along the measured motion (no simulation)
            coords, path, start = self._regression(coords, q0, speeds, states)
            how = (f"terms chosen by sequentially thresholded least squares on the missing "
                   f"generalized force along the measured motion, cross-validated on {FOLDS} "
                   "windows of the record")
        else:
            coords = self.locate(model, coords, scales) if len(coords) > 1 else coords
            names = [coefficient_name(c, term) for c in coords for term in TERMS]
            stop = int(TRAIN * len(s.data.x))
            train = Fitter(_slice(s.data, stop), s.fitter.max_nfev, s.fitter.x0_given,
                           s.fitter.fit_x0)
            try:
                train.start(model, model_parameters(base), s.linear_base)
                path = self._path(train, model, names, base, scales, stop)
            finally:
                train.close()
            start = {}
            how = (f"term sets fitted on the first {100 * TRAIN:.0f} % of the record, chosen "
                   "on the rest")
        if not path:
            return None
        best = min(e for _, e, _ in path)
        chosen = next(terms for terms, e, _ in sorted(path, key=lambda r: len(r[0]))
                      if e <= (1 + HELD_OUT_SLACK) * best)
        return self._final(model, coords, chosen, {**base, **start}, scales, before, path, q0,
                           speeds, notes, how)

    def _regression(self, coords, q0, speeds, states):
        """(coordinates, path, start values): at each coordinate the library regressed on the
        generalized force the model lacks there (measured motion, :func:`missing_force`), the
        coordinates whose force the library explains most (at most MAX_COORDINATES, within half
        of the best), and per coordinate the thresholding path with its cross-validated error;
        the path of the coordinates together (their sets joined step by step)."""
        s = self.search
        t, Q, U, A = states
        # against the model's own values: a refit has absorbed part of the missing force into
        # the springs and dampers (a damper doubled to stand in for a drag); the library's
        # linear terms take up what the model's own values leave
        R = missing_force(s.model, s.data, model_parameters(s.base_p), s.linear_base, t, Q, U,
                          A)
        paths, explained = {}, {}
        for c in coords:
            i = s.model.coordinates.index(c)
            r = R[:, i]
            Theta = np.column_stack([f(Q[:, i] - q0[c], U[:, i], speeds[c])
                                     for f in (TERMS[k][1] for k in TERMS)])
            paths[c] = threshold_path(Theta, r)
            explained[c] = paths[c][0][2]
        top = max(explained.values())
        keep = [c for c in sorted(coords, key=lambda c: -explained[c])
                if explained[c] >= 0.5 * top][:MAX_COORDINATES]
        steps = max(len(paths[c]) for c in keep)
        path, start = [], {}
        for k in range(steps):
            terms, err = [], 0.0
            for c in keep:
                active, cv, _, coef = paths[c][min(k, len(paths[c]) - 1)]
                terms += [coefficient_name(c, list(TERMS)[j]) for j in active]
                err += cv / len(keep)
            path.append((terms, err, None))
        best = min(e for _, e, _ in path)
        chosen = next(terms for terms, e, _ in sorted(path, key=lambda r: len(r[0]))
                      if e <= (1 + HELD_OUT_SLACK) * best)
        for c in keep:   # the chosen set's regression coefficients: where the fit starts
            for active, _, _, coef in paths[c]:
                names = [coefficient_name(c, list(TERMS)[j]) for j in active]
                if set(names) <= set(chosen) and len(names) == len(
                        [n for n in chosen if n.startswith(f"{PREFIX}{c}_")]):
                    start.update(dict(zip(names, coef, strict=True)))
                    break
        return keep, path, start

    def _path(self, train, model, names, base, scales, stop):
        """[(terms, held-out error, fitted parameters)] from all the terms down to one,
        dropping the least significant each time."""
        s = self.search
        path, active = [], list(names)
        while active:
            try:
                fitted = train.run(model, active + s.uncertain, base, s.linear_base, s.logs,
                                   scales, polish=False)
            except FAILURES:
                break
            if fitted is None:
                break
            p, _, _, x0, sure = fitted
            held = self._held_out(model, p, x0, stop)
            path.append((list(active), held, p))
            if len(active) == 1:
                break
            t = {m: abs(p[m]) / max(sure.parameters.get(m, {}).get("standard_error", np.inf),
                                    1e-300) for m in active}
            active.remove(min(active, key=lambda m: t[m]))
        return path

    def _held_out(self, model, p, x0, stop) -> float:
        """Mean NRMSE of the channels on the held-out samples (the whole record simulated from
        the training fit's initial state)."""
        s = self.search
        try:
            _, sim = s.fitter.residual(model, p, s.linear_base, x0, whole=True)
        except FAILURES:
            return np.inf
        errs = []
        for ch, d in s.data.channels.items():
            d = np.real(np.asarray(d))
            errs.append(float(np.sqrt(np.mean((np.real(sim[ch][stop:]) - d[stop:]) ** 2)) /
                              max(np.sqrt(np.mean(d ** 2)), 1e-300)))
        return float(np.mean(errs))

    def _final(self, model, coords, chosen, base, scales, before, path, q0, speeds, notes,
               how):
        s = self.search
        try:
            fitted = s.fitter.run(model, chosen + s.uncertain, base, s.linear_base, s.logs,
                                  scales)
        except FAILURES:
            return None
        if fitted is None:
            return None
        p, r, sim, x0, sure = fitted
        err = mean_error(r, s.data)
        rss = float(r @ r)
        loss = {}
        for m in chosen:   # what setting each term to zero loses
            try:
                rz = s.fitter.residual(model, {**p, m: 0.0}, s.linear_base, x0, whole=True)[0]
                loss[m] = max(float(rz @ rz) - rss, 0.0)
            except FAILURES:
                loss[m] = np.inf
        total = sum(v for v in loss.values() if np.isfinite(v)) or 1.0
        terms = []
        for m in chosen:
            c = next(cc for cc in coords if m.startswith(f"{PREFIX}{cc}_"))
            term = m[len(f"{PREFIX}{c}_"):]
            u = sure.parameters.get(m, {})
            shown = SHOWN[term].format(x=f"({c} - {q0[c]:.4g})" if q0[c] else c,
                                       u=f"{c}_rate", v=f"{speeds[c]:.3g}")
            terms.append({"coordinate": c, "term": term, "expression": shown,
                          "parameter": m, "coefficient": float(p[m]),
                "unit": coefficient_unit(term, self.kinds[c]),
                "standard_error": u.get("standard_error"), "interval_95": u.get("interval_95"),
                "share": float(loss[m] / total) if np.isfinite(loss[m]) else 1.0})
        terms.sort(key=lambda d: -d["share"])
        expressions = {c: force_expression(c, [t for t in TERMS if coefficient_name(c, t) in
                                               chosen], q0[c], speeds[c]) for c in coords
                       if any(m.startswith(f"{PREFIX}{c}_") for m in chosen)}
        notes.append(f"discovery: {how} (held-out errors " +
                     ", ".join(f"{len(t)} terms {e:.4g}" for t, e, _ in path) + ")")
        return Discovery(coords, terms, err, before,
                         [{"terms": t, "held_out_error": e} for t, e, _ in path], expressions,
                         {m: float(p[m]) for m in chosen},
                         {k: float(p[k]) for k in s.uncertain}, sim, x0)
