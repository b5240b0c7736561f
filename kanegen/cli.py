"""The ``kanegen`` command: generate, build, simulate, info.

A user error (bad model file, unknown name, failed build) prints one line ``kanegen: error: ...``
and exits with status 1; ``--help`` on every subcommand.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import KanegenError


def _model_arg(value: str):
    """A model file path or a bundled model name -> (description or None, loader target)."""
    from .models import model_path
    p = Path(value)
    if p.suffix == ".toml" or p.exists():
        return p
    bundled = model_path(value)
    if bundled.is_file():
        return bundled
    from .errors import ModelError, did_you_mean
    from .models import bundled_model_files
    names = [f.stem for f in bundled_model_files()]
    raise ModelError(f"no model file '{value}' and no bundled model of that name"
                     f"{did_you_mean(value, names)}; bundled: {', '.join(names)}")


def _default_out() -> Path:
    """generated/ of the checkout when run inside it, else ./generated."""
    repo = Path(__file__).resolve().parent.parent
    if (repo / "generated").is_dir() and (repo / "setup.py").is_file():
        return repo / "generated"
    return Path("generated")


def cmd_generate(args):
    import time
    from .codegen import generate
    from .model import read_model
    path = _model_arg(args.model)
    t0 = time.perf_counter()
    model = read_model(path)
    out = Path(args.out) if args.out else _default_out()
    folder = generate(model, out)
    info = {"model": model.name, "folder": str(folder), "coordinates": len(model.coordinates),
            "seconds": round(time.perf_counter() - t0, 3)}
    if args.build:
        from .build import build_folder
        info["extension"] = str(build_folder(folder))
    if args.json:
        print(json.dumps(info))
    else:
        print(f"generated {folder} ({info['coordinates']} coordinates, {info['seconds']} s)")
        if args.build:
            print(f"built {info['extension']}")


def cmd_build(args):
    from .build import build_folder
    from .codegen import generate
    from .model import read_model
    target = Path(args.model)
    if target.is_dir():
        folder = target
    else:
        model = read_model(_model_arg(args.model))
        from .build import cache_root
        folder = generate(model, Path(args.out) if args.out
                          else cache_root() / "generated" / model.source_hash[:16])
    so = build_folder(folder)
    print(json.dumps({"folder": str(folder), "extension": str(so)}) if args.json else f"built {so}")


def _load(value):
    from .build import load
    path = Path(value)
    if path.suffix == ".toml" or path.exists():
        return load(path)
    from .build import bundled_names
    if value in bundled_names():
        return load(value)
    return load(_model_arg(value))


def _parse_params(items):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise KanegenError(f"--param expects NAME=VALUE, got '{item}'")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise KanegenError(f"--param {k}: '{v}' is not a number") from None
    return out


def cmd_simulate(args):
    import numpy as np
    from .runtime import simulate
    model = _load(args.model)
    params = _parse_params(args.param)
    t0, t1 = args.t
    x0 = None
    if args.x0:
        x0 = {}
        for item in args.x0:
            k, _, v = item.partition("=")
            x0[k] = float(v)
    t_eval = np.linspace(t0, t1, args.samples)
    res = simulate(model, (t0, t1), x0=x0, params=params, t_eval=t_eval, method=args.method,
                   linear=True if args.linear else None)
    for out in (args.csv, args.plot):
        if out:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
    if args.csv:
        res.to_csv(args.csv)
    if args.plot:
        res.plot(args.plot, coordinates=args.plot_coordinates)
    summary = {"model": model.name, "samples": len(res.t), "t_end": float(res.t[-1]),
               "method": args.method, "linear": res.info["linear"],
               "max_abs": {c: float(np.max(np.abs(res.q[:, i])))
                           for i, c in enumerate(res.coordinates)}}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"simulated {model.name}: {len(res.t)} samples to t = {res.t[-1]:g} s"
              + (f", CSV {args.csv}" if args.csv else "") + (f", plot {args.plot}" if args.plot else ""))


def cmd_info(args):
    from .model import read_model
    from .topology import build_topology
    model = read_model(_model_arg(args.model))
    topo = build_topology(model)
    info = {"name": model.name, "description": model.description,
            "coordinates": model.coordinates,
            "parameters": {k: {"default": v, "unit": model.units.get(k, "")}
                           for k, v in model.parameters.items()},
            "inputs": model.inputs, "effects": list(model.effects),
            "bodies": [{"name": b.name, "parent": b.parent, "joint": b.joint,
                        "coordinates": [d.name for d in b.dofs]} for b in model.bodies],
            "lower_body_L1": list(topo.lower_body)}
    if args.json:
        print(json.dumps(info, indent=1))
        return
    print(f"{model.name}: {model.description}")
    print(f"{len(model.bodies)} bodies, {len(model.coordinates)} coordinates, "
          f"effects: {', '.join(model.effects)}")
    print("tree (body <- parent: joint coordinates):")
    for k, b in enumerate(model.bodies, 1):
        print(f"  {k:3d} {b.name} <- {b.parent}: {b.joint} {' '.join(d.name for d in b.dofs)}")
    print(f"L1 = {list(topo.lower_body)}")
    print("parameters:")
    for k, v in model.parameters.items():
        print(f"  {k} = {v:g} {model.units.get(k, '')}")
    print(f"inputs: {', '.join(model.inputs) or 'none'}")


def _frequencies(text):
    import numpy as np
    try:
        a, b, n = text.split(":")
        f = np.linspace(float(a), float(b), int(n))
    except ValueError:
        raise KanegenError(f"--f expects START:STOP:COUNT in Hz (e.g. 0.5:20:400), got '{text}'")
    if f[0] < 0 or int(n) < 2:
        raise KanegenError("--f: frequencies must be >= 0 Hz and COUNT >= 2")
    return f


def cmd_modes(args):
    from .analysis import modes, plot_mode_shapes
    model = _load(args.model)
    lin = model.linearize(p=_parse_params(args.param))
    md = modes(lin)
    rows = md.table(args.count)
    if args.plot:
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        plot_mode_shapes(model, lin, md, args.plot, count=min(args.count, 8),
                         p=_parse_params(args.param), plane=tuple(args.plane))
    if args.json:
        print(json.dumps({"model": model.name, "proportional_damping": md.proportional,
                          "modes": rows}, indent=1))
        return
    n_osc = int(md.oscillatory.sum())
    n_real = len(md.frequencies_hz) - n_osc
    print(f"{model.name}: {n_osc} oscillatory modes"
          + (f", {n_real} real roots of overdamped modes" if n_real else "")
          + ("" if md.proportional else " (non-proportional damping: complex modes)"))
    print(f"{'mode':>4} {'f (Hz)':>10} {'zeta':>8} {'f_d (Hz)':>10}  dominant coordinate")
    for r in rows:
        print(f"{r['mode']:>4} {r['frequency_hz']:>10.4f} {r['damping_ratio']:>8.4f} "
              f"{r['damped_frequency_hz']:>10.4f}  {r['dominant_coordinate']}")


def cmd_frf(args):
    from .analysis import frf, plot_frf
    model = _load(args.model)
    params = _parse_params(args.param)
    lin = model.linearize(p=params)
    f = _frequencies(args.f)
    responses = [frf(model, f, args.input, out, lin=lin, p=params) for out in args.output]
    if args.plot:
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        plot_frf(responses, args.plot, title=f"{model.name}: response to {args.input}")
    if args.json:
        print(json.dumps([r.to_dict() for r in responses]))
        return
    for r in responses:
        peaks = ", ".join(f"{fp:.3f} Hz: {m:.4g}" for fp, m in r.peaks())
        print(f"{r.output} / {r.input} ({r.output_unit} per {r.input_unit}): "
              f"peaks {peaks or 'none'}")


def cmd_compare(args):
    from .validation import compare
    model = _load(args.model)
    cmp = compare(model, args.data, params=_parse_params(args.param),
                  linear=True if args.linear else None)
    if args.plot:
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        cmp.plot(args.plot)
    if args.json:
        d = cmp.to_dict()
        print(json.dumps({"baseline": {"error": d["error"], "per_channel": d["per_channel"]},
                          "failures": d["failures"], "bands": d["bands"],
                          "dependence": d["dependence"]}, indent=1))
    else:
        print(cmp.summary())


def cmd_check(args):
    from .check import check
    model = _load(args.model)
    ref = None
    if args.reference:
        from .model import read_model
        ref = read_model(_model_arg(args.model))
    rungs = check(model, ref)
    if args.json:
        print(json.dumps([{"check": r.name, "passed": bool(r.passed), "value": float(r.value),
                           "tolerance": float(r.tolerance), "detail": r.detail} for r in rungs],
                         indent=1))
    else:
        for r in rungs:
            print(f"{'PASS' if r.passed else 'FAIL'}  {r.name}: {r.detail}")
    if not all(r.passed for r in rungs):
        raise KanegenError(f"{sum(not r.passed for r in rungs)} check(s) failed for "
                           f"model '{model.name}'")


def cmd_diagnose(args):
    from .diagnose import CANDIDATES, apply_candidate, diagnose
    cands = args.candidates.split(",") if args.candidates else None
    for cnd in cands or []:
        if cnd not in CANDIDATES:
            from .errors import did_you_mean
            raise KanegenError(f"unknown candidate effect '{cnd}'"
                               f"{did_you_mean(cnd, CANDIDATES)}; candidates: "
                               f"{', '.join(CANDIDATES)}")
    unc = args.uncertain.split(",") if args.uncertain is not None and args.uncertain else (
        [] if args.uncertain == "" else None)
    if args.report and not args.apply:
        raise KanegenError("--report DIR needs --apply (it compares the written model with the "
                           "data)")
    d = diagnose(_model_arg(args.model), args.data, candidates=cands, uncertain=unc,
                 pairs=not args.no_pairs)
    written = report = None
    if args.apply:
        if not d.candidates:
            raise KanegenError(f"nothing to apply: {d.verdict}")
        model_path = Path(_model_arg(args.model))
        out = Path(args.out) if args.out else model_path.with_name(
            f"{model_path.stem}_{d.candidates[0].effect.replace('+', '_')}.toml")
        written = apply_candidate(d, out, overwrite=args.force)
        from .build import load
        load(written)   # regenerate and rebuild it through the ordinary path
        if args.report:
            from .diagnose import write_report
            report = write_report(d, args.report, fixed_model_file=written)
    if args.json:
        out = d.to_dict()
        if written:
            out["applied"] = str(written)
        if report:
            out["report"] = str(report)
        print(json.dumps(out, indent=1))
    else:
        print(d.summary())
        if written:
            print(f"wrote {written}; compare it with: kanegen compare {written} {args.data}")
        if report:
            print(f"wrote {report} (with overlay.png, errors.png)")


def cmd_add_effect(args):
    from .diagnose import add_effect_to_file
    out, new, model = add_effect_to_file(_model_arg(args.model), args.effect,
                                         _parse_params(args.param), args.out, args.force,
                                         build=not args.no_build)
    zero = [n for n in new if n not in _parse_params(args.param)]
    if args.json:
        print(json.dumps({"written": str(out), "new_parameters": new, "left_at_zero": zero,
                          "built": model is not None}, indent=1))
        return
    print(f"wrote {out}" + (" and built it" if model is not None else ""))
    if new:
        print(f"new parameters: {', '.join(new)}")
    if zero:
        print(f"left at 0 (the effect does nothing until set): {', '.join(zero)}")


def build_parser():
    ap = argparse.ArgumentParser(prog="kanegen", description="Kane's equations -> compiled kernels")
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="derive a model and write its generated sources")
    g.add_argument("model", help="model TOML file or bundled model name")
    g.add_argument("--out", help="folder to write <model>/ into (default: the repo's generated/)")
    g.add_argument("--build", action="store_true", help="also compile into the build cache")
    g.add_argument("--json", action="store_true")
    g.set_defaults(func=cmd_generate)
    b = sub.add_parser("build", help="generate (into the cache) and compile a model")
    b.add_argument("model", help="model TOML file, bundled name, or generated folder")
    b.add_argument("--out", help="folder for the generated sources (default: the cache)")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_build)
    s = sub.add_parser("simulate", help="integrate a model; CSV and PNG out")
    s.add_argument("model", help="bundled model name or model TOML file")
    s.add_argument("--t", nargs=2, type=float, default=[0.0, 5.0], metavar=("T0", "T1"),
                   help="time span (s)")
    s.add_argument("--samples", type=int, default=501, help="output samples")
    s.add_argument("--x0", nargs="*", metavar="COORD=VALUE",
                   help="initial coordinates (others at equilibrium; COORD_rate for speeds)")
    s.add_argument("--param", nargs="*", metavar="NAME=VALUE", help="parameter overrides")
    s.add_argument("--method", default="LSODA",
                   help="solve_ivp method (LSODA: stiff/non-stiff switching with the exact Jacobian; RK45, DOP853, Radau, BDF)")
    s.add_argument("--linear", action="store_true", help="integrate the linearised model")
    s.add_argument("--csv", help="write t, q, u to this CSV file")
    s.add_argument("--plot", help="write a PNG plot of the coordinates")
    s.add_argument("--plot-coordinates", nargs="*", help="coordinates to plot")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_simulate)
    m = sub.add_parser("modes", help="natural frequencies, damping ratios, mode shapes")
    m.add_argument("model", help="bundled model name or model TOML file")
    m.add_argument("--count", type=int, default=12, help="modes to list")
    m.add_argument("--param", nargs="*", metavar="NAME=VALUE", help="parameter overrides")
    m.add_argument("--plot", help="PNG of mode shapes drawn on the body tree")
    m.add_argument("--plane", nargs=2, default=["x", "z"], choices=["x", "y", "z"],
                   help="ground-axes plane of the mode-shape plot")
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=cmd_modes)
    r = sub.add_parser("frf", help="frequency response between an input and outputs")
    r.add_argument("model", help="bundled model name or model TOML file")
    r.add_argument("--input", required=True,
                   help="model input (a load name, ground_acceleration), force:BODY[@X,Y,Z]:AXIS "
                        "or torque:BODY:AXIS")
    r.add_argument("--output", required=True, nargs="+",
                   help="COORD[.velocity|.acceleration] or "
                        "BODY[@X,Y,Z].displacement|velocity|acceleration.AXIS")
    r.add_argument("--f", default="0.5:20:400", help="START:STOP:COUNT in Hz")
    r.add_argument("--param", nargs="*", metavar="NAME=VALUE", help="parameter overrides")
    r.add_argument("--plot", help="PNG Bode plot")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=cmd_frf)
    c = sub.add_parser("compare", help="model vs measurement: errors per channel, where it fails")
    c.add_argument("model", help="bundled model name or model TOML file")
    c.add_argument("data", help="measurement CSV: t,<channel>,... or f,<ch>.re,<ch>.im,...")
    c.add_argument("--param", nargs="*", metavar="NAME=VALUE", help="parameter overrides")
    c.add_argument("--linear", action="store_true", help="simulate the linearised model")
    c.add_argument("--plot", help="PNG: measurement and model overlaid, residual beneath")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_compare)
    d = sub.add_parser("diagnose", help="which physical effect is missing: add, fit, rank")
    d.add_argument("model", help="model TOML file")
    d.add_argument("data", help="measurement CSV: t,<channel>,... (time domain) or "
                                "f,<ch>.re,<ch>.im,... (frequency domain: the linear candidates)")
    d.add_argument("--candidates", help="comma-separated effects to try (default: all the model "
                                        "lacks)")
    d.add_argument("--uncertain", help="comma-separated parameters refitted with each candidate "
                                       "(default: joint spring and damper parameters; '' none)")
    d.add_argument("--no-pairs", action="store_true", help="do not try pairs of effects")
    d.add_argument("--apply", action="store_true",
                   help="write a new model file with the best candidate and its fitted values")
    d.add_argument("--out", help="file for --apply (default MODEL_<effect>.toml; never the "
                                 "model file itself)")
    d.add_argument("--force", action="store_true", help="let --apply overwrite --out")
    d.add_argument("--report", metavar="DIR",
                   help="with --apply: write DIR/report.md, overlay.png and errors.png (before "
                        "and after, the after from compare on the written model)")
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=cmd_diagnose)
    a = sub.add_parser("add-effect", help="write a new model file with an effect added "
                                          "(and build it)")
    a.add_argument("model", help="model TOML file (only read)")
    a.add_argument("effect", help="large_motion, centrifugal, coriolis, viscous_damping, "
                                  "coulomb_friction, cubic_stiffness or gravity (a+b for two)")
    a.add_argument("--param", nargs="*", metavar="NAME=VALUE",
                   help="values of the new (or existing) parameters, e.g. c_cart_tx=12")
    a.add_argument("-o", "--out", help="output file (default MODEL_<effect>.toml)")
    a.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    a.add_argument("--no-build", action="store_true", help="write the file only")
    a.add_argument("--json", action="store_true")
    a.set_defaults(func=cmd_add_effect)
    k = sub.add_parser("check", help="verification ladder: mass matrix, Jacobian, energy "
                                     "balance, linear vs nonlinear, optional SymPy reference")
    k.add_argument("model", help="bundled model name or model TOML file")
    k.add_argument("--reference", action="store_true",
                   help="also compare with SymPy's KanesMethod (slow beyond a few DOF)")
    k.add_argument("--json", action="store_true")
    k.set_defaults(func=cmd_check)
    from .cli_reduce import add_reduce_parser
    add_reduce_parser(sub)
    i = sub.add_parser("info", help="coordinates, parameters and tree of a model")
    i.add_argument("model", help="model TOML file or bundled model name")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_info)
    return ap


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except KanegenError as exc:   # BuildError included: its text carries the compiler output
        print(f"kanegen: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # output piped into head & co.: stop quietly
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
