"""How sure a fit is: standard errors and 95 % intervals of the fitted parameters from the
Jacobian at the optimum, the pairs the channels hardly tell apart, the combinations they cannot
fix at all -- and, where the residual is not white (a model error, or coloured noise), intervals
from a bootstrap over windows of the record instead."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .candidates import parameter_bounds

# two-sided 95 % quantile of the normal distribution
Z95 = 1.959963984540054
# parameter estimates correlated beyond this cannot be told apart by the channels given
CORRELATED = 0.95
# a singular value of the unit-column Jacobian below this many finite-difference steps is a
# direction the channels do not see: differences of step 1e-3 left the exactly unidentifiable
# direction of a free decay's (k, m, c) at 0.021 and a spanned column at 0.003, against 0.45
# for the weakest identified direction
SPANNED_DIRECTION = 30.0
# a Jacobian column below this share of the largest one is rounding: the parameter is blind
BLIND = 1e-9
# the residual counts as white while every block's lag-1 autocorrelation stays within this
# (or 4 / sqrt(samples), a white residual's 4-sigma spread, when larger); beyond it the
# intervals come from a bootstrap over windows of the record
WHITE_LAG1 = 0.2
WINDOWS = 20          # windows of the record the bootstrap resamples (fewer on short blocks)
REPLICATES = 2000     # bootstrap replicates (each a k x k solve)


@dataclass
class Uncertainty:
    """How sure a fit is: ``parameters`` {name: {"standard_error", "interval_95": [lo,
    hi]}} (the parameter's units; an infinite error for the ``unidentifiable`` ones, of which
    the channels fix only a combination) and ``correlated`` [{"parameters": [a, b],
    "correlation": rho}], the pairs the channels hardly tell apart (|rho| > CORRELATED)."""
    parameters: dict
    correlated: list
    unidentifiable: list = None   # the parameters only a combination of which the data fix
    separating: list = None       # the unmeasured channels that would tell them apart
    blind: list = None            # parameters whose change moves no channel at all
    method: str = "jacobian"      # or "window bootstrap" (a residual that is not white)
    lag1: float = 0.0             # the residual's largest lag-1 autocorrelation

    def to_dict(self):
        return {"parameters": self.parameters, "correlated": self.correlated,
                "unidentifiable": list(self.unidentifiable or []),
                "separating": list(self.separating or []), "method": self.method,
                "residual_lag1": self.lag1}

    def pairs(self) -> list:
        """The pairs the channels cannot or hardly tell apart: [a, b] lists."""
        return confounded_pairs(self.correlated, self.unidentifiable or [])


def confounded_pairs(correlated, unidentifiable) -> list:
    """[a, b] lists of the parameters the channels hardly tell apart (the ``correlated``
    entries) and of neighbours among those they cannot fix alone (``unidentifiable``)."""
    lost = list(unidentifiable)
    return [p["parameters"] for p in correlated] + \
        [[a, b] for a, b in zip(lost, lost[1:], strict=False)]


def residual_lag1(fun, blocks) -> float:
    """The largest |lag-1 autocorrelation| of a stacked residual over its ``blocks`` (its
    channels, or their real and imaginary parts): about 1/sqrt(samples) when white, near 1
    when a model error or coloured noise leaves it smooth."""
    r = np.asarray(fun).reshape(blocks, -1)
    out = 0.0
    for x in r:
        xx = float(x @ x)
        if xx > 0 and len(x) > 2:
            out = max(out, abs(float(x[1:] @ x[:-1]) / xx))
    return out


def window_covariance(jac, fun, blocks, basis, seed=0):
    """Covariance of the fit variables from a bootstrap over windows of the record: the
    stacked residual's ``blocks`` (channels) are cut into WINDOWS windows in time, the
    windows drawn with replacement REPLICATES times, and each draw's Gauss-Newton step from
    the optimum taken -- a cluster bootstrap of the linearised fit, right for a residual
    correlated within a window (and of different size from window to window), which the
    Jacobian's s^2 (J^T J)^-1 takes as white. ``basis``: (rows: the directions the channels
    see, in units of the unit-column variables; their norms) -- steps only along them."""
    V, norms = basis
    N, _ = jac.shape
    n = N // blocks
    windows = int(max(4, min(WINDOWS, n // 10)))
    Jr = (jac / norms) @ V.T                     # N x r, the directions the channels see
    rows = np.arange(N).reshape(blocks, n)
    edges = np.linspace(0, n, windows + 1).astype(int)
    A, b = [], []
    for w in range(windows):
        sel = rows[:, edges[w]:edges[w + 1]].ravel()
        A.append(Jr[sel].T @ Jr[sel])
        b.append(Jr[sel].T @ fun[sel])
    A, b = np.array(A), np.array(b)
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(windows, np.full(windows, 1.0 / windows), size=REPLICATES)
    As = np.einsum("bw,wij->bij", counts, A)     # every draw's normal equations at once
    bs = counts @ b
    try:
        steps = -np.linalg.solve(As, bs[..., None])[..., 0]
    except np.linalg.LinAlgError:                 # a draw without some direction: one by one
        steps = np.array([-np.linalg.lstsq(a_, b_, rcond=None)[0] for a_, b_ in zip(As, bs,
                                                                                   strict=True)])
    dz = (steps @ V) / norms                     # back in the fit's own variables
    return np.cov(dz.T).reshape(len(norms), len(norms))


def parameter_uncertainty(jac, fun, z, names, p, logs, scales, diff_step,
                          blocks=None) -> Uncertainty:
    """Linearised least-squares uncertainty at an optimum z of the fit variables (``names``
    first, then any initial-state values, which are marginalised out): cov(z) = s^2 (J^T J)^-1
    with s^2 = |r|^2 / (N - k), the residual's own variance -- a model short of the data
    widens the intervals rather than claiming the noise level. A parameter fitted on a log
    scale (``logs``) gets exp(z -+ 1.96 se_z), the others p -+ 1.96 se (``scales``: their units
    per fit variable). Columns the others span (a rank the channels lack) give an infinite
    standard error (below SPANNED_DIRECTION finite-difference steps ``diff_step``: the noise
    of a difference Jacobian). ``blocks``: how many equal blocks the residual stacks (its
    channels); when given and the residual is not white (a block's lag-1 autocorrelation
    beyond WHITE_LAG1: a model error, coloured noise), the covariance is a bootstrap over
    windows of the record (:func:`window_covariance`), since with a correlated residual the
    Jacobian's intervals are too narrow."""
    N, k = jac.shape
    n_p = len(names)
    if N <= k or not np.all(np.isfinite(jac)):
        return Uncertainty({}, [])
    s2 = float(fun @ fun) / (N - k)
    # on unit columns a direction the others span shows as a singular value at the
    # finite differences' noise (0.003 for an exactly spanned column, see SPANNED), not 0:
    # below SPANNED it is a direction the channels do not see
    raw = np.linalg.norm(jac, axis=0)
    norms = np.where(raw > 0, raw, 1.0)
    _, S, Vt = np.linalg.svd(jac / norms, full_matrices=False)
    keep = S > SPANNED_DIRECTION * diff_step
    inv = np.where(keep, 1.0 / np.where(keep, S, 1.0) ** 2, 0.0)
    cov = ((Vt.T * inv) @ Vt) / np.outer(norms, norms) * s2
    method, lag1 = "jacobian", 0.0
    if blocks:
        lag1 = residual_lag1(fun, blocks)
        if lag1 > max(WHITE_LAG1, 4.0 / np.sqrt(N / blocks)) and np.any(keep):
            cov = window_covariance(jac, fun, blocks, (Vt[keep], norms))
            method = "window bootstrap"
    lost = ~keep   # directions the channels do not see: infinite variance along them
    # a parameter takes part in a direction the data do not see (not by rounding): the
    # direction back in the fit's own variables (O(1): logs or probe-scale units)
    spanned = np.zeros(n_p, bool)
    for v in Vt[lost]:
        vz = v / norms
        spanned |= np.abs(vz[:n_p]) > 0.1 * np.max(np.abs(vz))
    out = {}
    for i, n in enumerate(names):
        se_z = float(np.sqrt(max(cov[i, i], 0.0))) if not spanned[i] else float("inf")
        if n in logs:
            se = p[n] * se_z
            lo, hi = (float(np.exp(min(z[i] - Z95 * se_z, 700.0))),
                      float(np.exp(min(z[i] + Z95 * se_z, 700.0))))
        else:
            se = abs(scales[n]) * se_z
            lo, hi = p[n] - Z95 * se, p[n] + Z95 * se
            b_lo, b_hi = parameter_bounds(n)
            lo, hi = max(lo, b_lo * scales[n]), min(hi, b_hi * scales[n])
        out[n] = {"standard_error": float(se), "interval_95": [float(lo), float(hi)]}
    pairs = []
    d = np.sqrt(np.clip(np.diag(cov)[:n_p], 1e-300, None))
    for i in range(n_p):
        for j in range(i + 1, n_p):
            if spanned[i] or spanned[j]:
                continue
            rho = float(cov[i, j] / (d[i] * d[j]))
            if abs(rho) > CORRELATED:
                pairs.append({"parameters": [names[i], names[j]], "correlation": rho})
    # a column at rounding level: the parameter moves no channel at all (the fit had no
    # gradient in it)
    blind = [n for n, c in zip(names, raw[:n_p], strict=True) if c <= BLIND * np.max(raw)]
    return Uncertainty(out, pairs, [n for n, lost in zip(names, spanned, strict=True) if lost],
                       blind=blind, method=method, lag1=float(lag1))
