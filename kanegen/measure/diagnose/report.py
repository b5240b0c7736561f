"""What a diagnosis found and how it is shown: :class:`Diagnosis` (text summary, JSON, the
overlay plot of measurement and models) and :func:`write_report` (report.md with the overlay
and the per-channel error bars). Errors are NRMSEs rms(model - data) / rms(data)."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...loader import load
from ..compare import compare


@dataclass
class Diagnosis:
    """What :func:`diagnose` found: ``baseline`` (error, per channel), ``failures`` (worst
    windows), ``candidates`` (best first), ``verdict``, ``adequate``, ``noise_level``,
    ``refit`` (the uncertain parameters alone), timings; ``plot()`` draws it."""
    baseline: dict
    failures: list
    candidates: list
    adequate: bool
    verdict: str
    noise_level: float
    refit: dict
    seconds: float
    model_file: str = ""
    model_data: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    tried_pairs: bool = False
    floor: float = 0.0
    build_seconds: float = 0.0
    simulations: int = 0
    comparison: object = field(default=None, repr=False)    # baseline Comparison
    measurement: object = field(default=None, repr=False)
    not_supported: list = field(default_factory=list)   # fitted, not supported by the data
    discovery: object = None    # a discovered generalized force (.discover.Discovery)

    @property
    def verdict_kind(self) -> str:
        """"adequate", "refit", "missing effect" or "unexplained"."""
        for kind in ("adequate", "refit", "missing effect", "unexplained"):
            if self.verdict.startswith(kind):
                return kind
        return "unexplained"

    def ranked(self) -> list:
        """The ranked entries of the JSON's ``candidates``, first the one the verdict names:
        the refit (``"effect": "refit"``, its error and parameters) when the verdict is a
        refit, the effect when one is missing; none when the model is adequate."""
        if self.verdict_kind == "adequate":
            return []
        out = [c.to_dict() for c in self.candidates]
        if self.verdict_kind == "refit" and self.refit:
            out.insert(0, {"effect": "refit", "error": self.refit["error"],
                           "improvement": self.baseline["error"] / max(self.refit["error"],
                                                                       1e-300),
                           "parameters": self.refit["parameters"],
                           "refit_shift": self.refit["shift"],
                           "uncertainty": uncertainty_dict(self.refit)})
        return out

    @property
    def best(self):
        return self.candidates[0] if self.candidates else None

    def closest(self, count=3) -> list:
        """The fits that came closest, supported or not: [{effect, error}], best first (what an
        unexplained verdict reports)."""
        fits = [c for c in self.candidates + self.not_supported if not c.no_effect]
        out = [{"effect": c.effect, "error": c.error} for c in fits]
        if self.refit:
            out.append({"effect": "refit", "error": self.refit["error"]})
        return sorted(out, key=lambda c: c["error"])[:count]

    def to_dict(self):
        unexplained = self.verdict_kind == "unexplained"
        return {"baseline": self.baseline, "failures": self.failures,
                "candidates": self.ranked(), "adequate": self.adequate,
                "verdict_kind": self.verdict_kind, "unexplained": unexplained,
                "closest": self.closest() if unexplained else [],
                "not_supported": [c.to_dict() for c in self.not_supported],
                "verdict": self.verdict, "noise_level": self.noise_level, "refit": self.refit,
                "pairs_tried": self.tried_pairs, "notes": self.notes, "seconds": self.seconds,
                "build_seconds": self.build_seconds, "simulations": self.simulations,
                "discovery": self.discovery.to_dict() if self.discovery else None}

    def to_json(self):
        return json.dumps(self.to_dict(), indent=1)

    def _interval_method(self) -> str:
        """How the intervals were made, when not all from the Jacobian: a residual that is not
        white (a model error, or coloured noise) makes the Jacobian's too narrow."""
        fits = [uncertainty_dict(self.refit)] if self.refit else []
        fits += [uncertainty_dict(c) for c in self.candidates]
        boot = [u for u in fits if u and u.get("method") == "window bootstrap"]
        if not boot:
            return ""
        lag = max(u.get("residual_lag1", 0.0) for u in boot)
        which = "every fit" if len(boot) == len(fits) else f"{len(boot)} of {len(fits)} fits"
        return (f"; for {which} from a bootstrap over windows of the record: the residual is "
                f"not white, lag-1 autocorrelation up to {lag:.2f}")

    def summary(self):
        lines = [f"baseline error {self.baseline['error']:.4f} (noise level about "
                 f"{self.noise_level:.4f}); verdict: {self.verdict}"]
        if self.refit:
            sure = uncertainty_dict(self.refit)
            lines.append(f"refit of uncertain parameters alone: error {self.refit['error']:.4f} "
                         f"{format_fitted(self.refit['parameters'], sure)}")
            if correlated_sentence(sure):
                lines.append(f"      {correlated_sentence(sure)}")
        if self.tried_pairs:
            lines.append("no single candidate closed the gap with the model's own values: "
                         "pairs were tried")
        if self.verdict_kind == "unexplained":
            lines.append("closest fits: " + ", ".join(f"{c['effect']} {c['error']:.4f}"
                                                      for c in self.closest()) +
                         f" (noise level {self.noise_level:.4f})")
        if self.discovery is not None:
            lines.append(self.discovery.sentence())
            for t in self.discovery.terms:
                lo, hi = t["interval_95"] or (float("nan"), float("nan"))
                lines.append(f"      {t['coefficient']:+.4g} [{lo:.4g}, {hi:.4g}] "
                             f"{t['unit']} x {t['expression']}  ({100 * t['share']:.0f} % of "
                             "its gain)")
        if self.refit or self.candidates:
            lines.append("(fitted values with their 95 % intervals in brackets" +
                         self._interval_method() + ")")
        for c in self.candidates:
            sure = uncertainty_dict(c)
            lines.append(f"  {c.effect:<34} error {c.error:.4f}  x{c.improvement:.1f} better  "
                         f"{format_fitted(c.parameters, sure)}\n      {c.evidence}")
            if c.refitted:
                lines.append(f"      refitted with it: {format_fitted(c.refitted, sure)}")
            if correlated_sentence(sure):
                lines.append(f"      {correlated_sentence(sure)}")
        if self.not_supported:
            lines.append("not supported by the data:")
        for c in self.not_supported:
            lines.append(f"  {c.effect:<34} error {c.error:.4f}  {c.reason}")
        lines += [f"note: {n}" for n in self.notes]
        lines.append(f"({self.seconds:.1f} s, of which builds {self.build_seconds:.1f} s; "
                     f"{self.simulations} simulations)")
        return "\n".join(lines)

    def plot(self, path=None, after=None, after_label=None, max_channels=4):
        """Per channel: the measurement, the model as given and the model with the best
        candidate (or ``after``: channel -> samples) overlaid, both residuals beneath."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        best, found = self.best, self.discovery
        if after is None and found is not None and (best is None or found.error < best.error):
            after, after_label = found.model, "with the discovered force"
        if after is None and best is not None:
            after, after_label = best.model, f"with {best.effect}"
        t = self.measurement.x
        chans = list(self.baseline["per_channel"])[:max_channels]
        fig, axes = plt.subplots(2 * len(chans), 1, figsize=(10, 3.4 * len(chans) + 0.6),
                                 sharex=True, squeeze=False,
                                 gridspec_kw={"height_ratios": [2.2, 1] * len(chans)})
        for k, ch in enumerate(chans):
            a1, a2 = axes[2 * k][0], axes[2 * k + 1][0]
            freq = self.measurement.kind == "frequency"
            conv = np.abs if freq else np.real
            d = conv(self.measurement.channels[ch])
            m0 = conv(self.comparison.model[ch])
            e0 = self.baseline["per_channel"][ch]["error"]
            a1.plot(t, d, color="0.1", lw=2.6, label="measurement")
            a1.plot(t, m0, color="C3", lw=1.0, ls="--",
                    label=f"model as given{'' if freq else ', initial state fitted'} "
                          f"({e0:.3f})")
            a2.plot(t, m0 - d, color="C3", lw=0.9, label="model as given")
            if after is not None:
                m1 = conv(after[ch])
                raw = self.measurement.channels[ch]
                e1 = float(np.sqrt(np.mean(np.abs(after[ch] - raw) ** 2)) /
                           max(np.sqrt(np.mean(np.abs(raw) ** 2)), 1e-300))
                a1.plot(t, m1, color="#7CFC00", lw=0.9, label=f"{after_label} ({e1:.3f})")
                a2.plot(t, m1 - d, color="C2", lw=0.9, label=after_label)
            if freq:
                a1.set_yscale("log")
            a1.set_ylabel(f"|{ch}|" if freq else ch, fontsize=9)
            a1.set_title(f"{ch}: measurement and models (NRMSE in brackets)", fontsize=10,
                         loc="left")
            a1.legend(fontsize=8, loc="upper right", framealpha=0.85)
            a2.set_ylabel("|model| - |data|" if freq else "model - data", fontsize=9)
            a2.legend(fontsize=7, loc="upper right", framealpha=0.85)
            for a in (a1, a2):
                a.grid(alpha=0.3)
                a.tick_params(labelsize=8)
        axes[-1][0].set_xlabel("frequency (Hz)" if self.measurement.kind == "frequency"
                               else "time (s)", fontsize=9)
        fig.suptitle(f"{Path(self.model_file).name}: {self.verdict}", fontsize=10)
        fig.tight_layout()
        if path:
            fig.savefig(path, dpi=110)
            plt.close(fig)
        return fig


def format_params(params):
    """Parameter values as text: '{name: value, ...}'."""
    return "{" + ", ".join(f"{k}: {v:.4g}" for k, v in params.items()) + "}"


def uncertainty_dict(fitted) -> dict:
    """A candidate's or the refit's uncertainty as data ({} when there is none)."""
    u = fitted.get("uncertainty") if isinstance(fitted, dict) else fitted.uncertainty
    if u is None:
        return {}
    return u if isinstance(u, dict) else u.to_dict()


def format_interval(name, value, uncertainty) -> str:
    """'value [lo, hi]' with the 95 % interval where the fit gives one."""
    u = uncertainty.get("parameters", {}).get(name)
    if u is None:
        return f"{value:.4g}"
    if not np.isfinite(u["standard_error"]):
        return f"{value:.4g} [not identifiable]"
    lo, hi = u["interval_95"]
    return f"{value:.4g} [{lo:.4g}, {hi:.4g}]"


def format_fitted(params, uncertainty) -> str:
    """Fitted values as text, each with its 95 % interval: '{name: value [lo, hi], ...}'."""
    return "{" + ", ".join(f"{k}: {format_interval(k, v, uncertainty)}"
                           for k, v in params.items()) + "}"


def correlated_sentence(uncertainty) -> str:
    """The fitted parameters the channels cannot tell apart, as a sentence ("" for none)."""
    pairs, lost = uncertainty.get("correlated", []), uncertainty.get("unidentifiable", [])
    out = []
    if len(lost) == 1:
        out.append(f"{lost[0]} is not fixed by these channels (near its fitted value it "
                   "changes none of them)")
    elif lost:
        out.append("only a combination of " + ", ".join(lost) + " is fixed by these channels "
                   "(each alone is not identifiable)")
    if pairs:
        out.append("hardly told apart by these channels: " + "; ".join(
            f"{a} and {b} (correlation {p['correlation']:+.3f})"
            for p in pairs for a, b in [p["parameters"]]))
    for p in uncertainty.get("separating", []):
        a, b = p["parameters"]
        out.append(f"measuring {p['channel']} would tell {a} from {b} (separation "
                   f"{p['separation']:.2f} against {p['measured_separation']:.2f} from the "
                   "channels measured)")
    return "; ".join(out)


def write_report(diagnosis: Diagnosis, folder, fixed_model_file=None, index=0,
                 fixed_record=None) -> Path:
    """A before/after report in ``folder``: report.md, overlay.png (measurement, the model,
    the model with the candidate), errors.png (error per channel before and after) and
    report.json (the table's numbers as data: ``channels`` {channel: {"before", "after"}},
    ``mean`` {"before", "after"}, NRMSEs, "after" None without a candidate; the ``verdict``,
    the ``effect`` and the ``after_source``: the written file's name or "fit"). The 'after'
    numbers are those of ``compare`` on the written model file when one is given (an
    independent check that the file reproduces the fit), else the candidate's own; against
    ``fixed_record`` (the measurement with a sensor fault taken out) when one is given."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    d = diagnosis
    cand = d.candidates[index] if d.candidates else None
    after, label = None, ""
    discovered = fixed_model_file is not None and d.discovery is not None and \
        d.verdict_kind == "unexplained"
    if cand is not None:
        after, label = cand.model, f"with {cand.effect}"
        after_err = dict(cand.per_channel)
        after_total = cand.error
    if fixed_model_file is not None and cand is not None:
        cmp = compare(load(fixed_model_file), fixed_record if fixed_record is not None else
                      d.measurement)
        after_err, after_total = {k: v["error"] for k, v in cmp.per_channel.items()}, cmp.error
        label = f"{Path(fixed_model_file).name}"
        if fixed_record is None:
            after = cmp.model
        else:   # the written model read through the faulty sensors, on the record's own grid
            label += " through the fitted sensor fault"
    d.plot(folder / "overlay.png", after=after, after_label=label)
    plot_errors(d, folder / "errors.png", after_err if cand else None, label)
    lines = [f"# {Path(d.model_file).name} against {Path(d.measurement.source).name}", "",
             f"Verdict: **{d.verdict}**", "",
             f"Noise level estimated from the data: {d.noise_level:.4f} (NRMSE); the model "
             f"counts as adequate below {d.floor:.4f}.", ""]
    lines += ["| channel | error before | error after |", "|---|---|---|"]
    for ch, v in d.baseline["per_channel"].items():
        a = f"{after_err[ch]:.4f}" if cand else "-"
        lines.append(f"| {ch} | {v['error']:.4f} | {a} |")
    lines.append(f"| **mean** | **{d.baseline['error']:.4f}** | "
                 f"**{after_total:.4f}** |" if cand else f"| **mean** | "
                 f"**{d.baseline['error']:.4f}** | - |")
    lines += ["", "![measurement, model before and after](overlay.png)", "",
              "![error per channel before and after](errors.png)", ""]
    if cand is not None:
        change = (f"The record's sensor fault **{cand.effect}** was taken out of the record "
                  "(the 'after' errors are against the corrected record)"
                  if fixed_record is not None else
                  f"The model was changed by adding **{cand.effect}**")
        if discovered:
            change = ("No candidate explained the data; the model was changed by adding the "
                      f"**discovered force** ({d.discovery.sentence()})")
        lines += [change +
                  (f", written to `{Path(fixed_model_file).name}`" if fixed_model_file else "") +
                  ", fitted values (95 % intervals in brackets): " + (", ".join(
                      f"`{k}` = {format_interval(k, v, uncertainty_dict(cand))}" for k, v in
                      {**cand.parameters, **cand.refitted}.items()) or "none") + ".",
                  "", f"Evidence: {cand.evidence}.", ""]
        if correlated_sentence(uncertainty_dict(cand)):
            lines += [f"The fitted values {correlated_sentence(uncertainty_dict(cand))}.", ""]
    if d.candidates:
        lines += ["## All candidates", "", "| effect | error | improvement | parameters | "
                  "evidence |", "|---|---|---|---|---|"]
        for c in d.candidates:
            lines.append(f"| {c.effect} | {c.error:.4f} | x{c.improvement:.1f} | "
                         f"{format_params(c.parameters)} | {c.evidence} |")
        lines.append("")
    if d.refit:
        lines += [f"Refit of the uncertain parameters alone: error {d.refit['error']:.4f}, "
                  f"{format_fitted(d.refit['parameters'], uncertainty_dict(d.refit))}.", ""]
    lines += [f"note: {n}" for n in d.notes]
    lines.append(f"\n({d.seconds:.1f} s, {d.simulations} simulations)")
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    table = {"verdict": d.verdict, "effect": cand.effect if cand else None,
             "after_source": (Path(fixed_model_file).name if fixed_model_file else "fit")
             if cand else None,
             "channels": {ch: {"before": v["error"], "after": after_err[ch] if cand else None}
                          for ch, v in d.baseline["per_channel"].items()},
             "mean": {"before": d.baseline["error"], "after": after_total if cand else None}}
    (folder / "report.json").write_text(json.dumps(table, indent=1) + "\n")
    return path


def plot_errors(d, path, after_err, label):
    """A bar chart of the error per channel before and after (``after_err``: channel ->
    error, or None), with the noise level, saved to ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    chans = list(d.baseline["per_channel"])
    before = [d.baseline["per_channel"][c]["error"] for c in chans]
    fig, ax = plt.subplots(figsize=(max(5.5, 1.4 * len(chans) + 3.0), 4.0))
    x = np.arange(len(chans))
    w = 0.38
    b1 = ax.bar(x - w / 2, before, w, color="0.55", label="model as given")
    bars = [b1]
    if after_err is not None:
        b2 = ax.bar(x + w / 2, [after_err[c] for c in chans], w, color="C2",
                    label=f"after ({label})")
        bars.append(b2)
    for bs in bars:
        for b in bs:
            ax.annotate(f"{b.get_height():.3g}", (b.get_x() + b.get_width() / 2,
                                                  b.get_height()),
                        ha="center", va="bottom", fontsize=8, xytext=(0, 2),
                        textcoords="offset points",
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.axhline(d.noise_level, color="C3", lw=1, ls="--",
               label=f"noise level {d.noise_level:.3g}")
    ax.set_yscale("log")
    ax.set_xticks(x, chans, fontsize=9)
    ax.set_xlim(-0.9, len(chans) - 0.1)
    ax.set_ylabel("NRMSE  rms(model - data) / rms(data)", fontsize=9)
    ax.set_title("error per channel, before and after", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(axis="y", alpha=0.3, which="both")
    lo = min([v for v in before + (list(after_err.values()) if after_err else []) if v > 0] +
             [d.noise_level or 1e-3])
    ax.set_ylim(lo / 3, max(before) * 30)   # room for the legend above the bars
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
