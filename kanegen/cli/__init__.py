"""The ``kanegen`` command: its parser and ``main``; the subcommands are in
:mod:`kanegen.cli.commands` (generate, build, simulate, info, modes, frf, compare, diagnose,
add-effect, check, new) and :mod:`kanegen.cli.reduce`.

A user error (bad model file, unknown name, failed build) prints one line ``kanegen: error: ...``
and exits with status 1 (a bad command line: 2); with ``--json`` the error is one JSON object
``{"schema_version": 1, "command": ..., "error": "..."}`` on stdout instead, and every result
one object whose keys :mod:`kanegen.cli.output` lists. ``--help`` on every subcommand.
"""
from __future__ import annotations

import sys

from ..errors import KanegenError
from . import output
from .commands import (
    cmd_add_effect,
    cmd_build,
    cmd_check,
    cmd_compare,
    cmd_diagnose,
    cmd_frf,
    cmd_generate,
    cmd_info,
    cmd_modes,
    cmd_new,
    cmd_simulate,
)
from .common import JSON_HELP, MODEL_HELP, ArgumentParser, Reported, report_error

STARTER_KINDS = ["pendulum", "chain", "rod"]     # kanegen.cli.starter.KINDS
SIMULATION_METHODS = ["auto", "exact", "exponential", "dopri", "lsoda", "LSODA", "RK45", "RK23",
                      "DOP853", "Radau", "BDF"]   # kanegen.simulation.METHODS + SCIPY_METHODS



def add_x0_arguments(parser):
    """--x0 and --fit-x0 of compare and diagnose."""
    parser.add_argument("--x0", nargs="*", action="extend", metavar="NAME=VALUE",
                        help="known initial values, used as given (SI units: coordinates in "
                             "m or rad, NAME_rate in m/s or rad/s; several as A=1 B=2 or "
                             "A=1,B=2); the other measured ones are fitted to the record")
    parser.add_argument("--fit-x0", choices=("yes", "no"), default="yes",
                        help="fit the measured coordinates' initial state (default yes; no: "
                             "the --x0 values as given, the others from the first samples)")

def build_parser():
    ap = ArgumentParser(prog="kanegen", description="Kane's equations -> compiled kernels")
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="derive a model and write its generated sources")
    g.add_argument("model", help=MODEL_HELP)
    g.add_argument("--out", help="folder to write <model>/ into (default: ./generated)")
    g.add_argument("--build", action="store_true", help="also compile into the build cache")
    g.add_argument("--json", action="store_true", help=JSON_HELP)
    g.set_defaults(func=cmd_generate)
    b = sub.add_parser("build", help="generate (into the cache) and compile a model")
    b.add_argument("model", help=MODEL_HELP + ", or a generated folder")
    b.add_argument("--out", help="folder for the generated sources (default: the cache)")
    b.add_argument("--json", action="store_true", help=JSON_HELP)
    b.set_defaults(func=cmd_build)
    s = sub.add_parser("simulate", help="integrate a model; CSV and PNG out")
    s.add_argument("model", help=MODEL_HELP)
    s.add_argument("--t", nargs=2, type=float, default=[0.0, 5.0], metavar=("T0", "T1"),
                   help="time span (s)")
    s.add_argument("--samples", type=int, default=501, help="output samples")
    s.add_argument("--x0", nargs="*", action="extend", metavar="COORD=VALUE",
                   help="initial coordinates (others at equilibrium; COORD_rate for speeds)")
    s.add_argument("--param", nargs="*", action="extend", metavar="NAME=VALUE",
                   help="parameter overrides")
    s.add_argument("--method", default="auto", choices=SIMULATION_METHODS,
                   help="integration method: auto (the fastest that applies), exact or "
                        "exponential (small-motion models), dopri (the generated C "
                        "integrator), lsoda (odeint with the exact Jacobian), or a solve_ivp "
                        "method")
    s.add_argument("--linear", action="store_true", help="integrate the linearised model")
    s.add_argument("--csv", help="write t, q, u to this CSV file")
    s.add_argument("--plot", help="write a PNG plot of the coordinates")
    s.add_argument("--plot-coordinates", nargs="*", action="extend", help="coordinates to plot")
    s.add_argument("--json", action="store_true", help=JSON_HELP)
    s.set_defaults(func=cmd_simulate)
    m = sub.add_parser("modes", help="natural frequencies, damping ratios, mode shapes")
    m.add_argument("model", help=MODEL_HELP)
    m.add_argument("--count", type=int, default=12, help="modes to list")
    m.add_argument("--param", nargs="*", action="extend", metavar="NAME=VALUE",
                   help="parameter overrides")
    m.add_argument("--plot", help="PNG of mode shapes drawn on the body tree")
    m.add_argument("--plane", nargs=2, choices=["x", "y", "z"],
                   help="ground-axes plane of every mode-shape panel (default: for each mode "
                        "the plane where it moves most)")
    m.add_argument("--json", action="store_true", help=JSON_HELP)
    m.set_defaults(func=cmd_modes)
    r = sub.add_parser("frf", help="frequency response between an input and outputs")
    r.add_argument("model", help=MODEL_HELP)
    r.add_argument("--input", required=True,
                   help="model input (a load name, ground_acceleration), force:BODY[@X,Y,Z]:AXIS "
                        "or torque:BODY:AXIS")
    r.add_argument("--output", required=True, nargs="+", action="extend",
                   help="COORD[.velocity|.acceleration], a model output ([[output]] name) "
                        "or BODY[@X,Y,Z].displacement|velocity|acceleration.AXIS")
    r.add_argument("--f", default="0.5:20:400", help="START:STOP:COUNT in Hz")
    r.add_argument("--param", nargs="*", action="extend", metavar="NAME=VALUE",
                   help="parameter overrides")
    r.add_argument("--plot", help="PNG Bode plot (magnitude and phase)")
    r.add_argument("--magnitude", default="auto", choices=["auto", "log", "linear"],
                   help="the plot's magnitude axis: auto is log when the magnitude spans more "
                        "than a decade")
    r.add_argument("--json", action="store_true", help=JSON_HELP)
    r.set_defaults(func=cmd_frf)
    c = sub.add_parser("compare", help="model vs measurement: errors per channel, where it fails")
    c.add_argument("model", help=MODEL_HELP)
    c.add_argument("data", help="measurement CSV: t,<channel>,... or f,<ch>.re,<ch>.im,...")
    c.add_argument("--param", nargs="*", action="extend", metavar="NAME=VALUE",
                   help="parameter overrides")
    c.add_argument("--linear", action="store_true", help="simulate the linearised model")
    c.add_argument("--plot", help="PNG: measurement and model overlaid, residual beneath")
    add_x0_arguments(c)
    c.add_argument("--json", action="store_true", help=JSON_HELP)
    c.set_defaults(func=cmd_compare)
    d = sub.add_parser("diagnose", help="which physical effect is missing: add, fit, rank")
    d.add_argument("model", help="model TOML file")
    d.add_argument("data", help="measurement CSV: t,<channel>,... (time domain) or "
                                "f,<ch>.re,<ch>.im,... (frequency domain: the linear candidates)")
    d.add_argument("--candidates", help="comma-separated effects to try (default: all the model "
                                        "lacks; the sensor faults sensor_delay, sensor_gain, "
                                        "sensor_offset when no physical one closes the gap)")
    d.add_argument("--uncertain", help="comma-separated parameters refitted with each candidate "
                                       "(default: of the physical parameters those the data "
                                       "identify; '' none)")
    d.add_argument("--no-pairs", action="store_true", help="do not try pairs of effects")
    d.add_argument("--no-discover", action="store_true",
                   help="when no candidate explains the data, do not look for the form of the "
                        "missing force (a sparse library of terms)")
    d.add_argument("--compliant", metavar="BODY.PRIMITIVE,...",
                   help="degrees of freedom the model holds fixed that could be compliant "
                        "(e.g. mount.tx,arm.rx): each released with a fitted spring and damper "
                        "(the compliant_joint candidate)")
    add_x0_arguments(d)
    d.add_argument("--apply", action="store_true",
                   help="write a new model file with the best candidate and its fitted values "
                        "(a sensor fault: the record with it taken out, DATA_corrected.csv "
                        "beside the model file)")
    d.add_argument("--out", help="file for --apply (default MODEL_<effect>.toml; never the "
                                 "model file itself)")
    d.add_argument("--force", action="store_true", help="let --apply overwrite --out")
    d.add_argument("--report", metavar="DIR",
                   help="with --apply: write DIR/report.md, overlay.png and errors.png (before "
                        "and after, the after from compare on the written model)")
    d.add_argument("--json", action="store_true", help=JSON_HELP)
    d.set_defaults(func=cmd_diagnose)
    a = sub.add_parser("add-effect", help="write a new model file with an effect added "
                                          "(and build it)")
    a.add_argument("model", help="model TOML file (only read)")
    a.add_argument("effect", help="large_motion, centrifugal, coriolis, viscous_damping, "
                                  "coulomb_friction, cubic_stiffness, gravity, "
                                  "quadratic_damping, backlash or bilinear_stiffness (a+b for "
                                  "two)")
    a.add_argument("--param", nargs="*", action="extend", metavar="NAME=VALUE",
                   help="values of the new (or existing) parameters, e.g. c_cart_tx=12")
    a.add_argument("-o", "--out", help="output file (default MODEL_<effect>.toml)")
    a.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    a.add_argument("--no-build", action="store_true", help="write the file only")
    a.add_argument("--json", action="store_true", help=JSON_HELP)
    a.set_defaults(func=cmd_add_effect)
    k = sub.add_parser("check", help="verification ladder: mass matrix, Jacobian, energy "
                                     "balance, linear vs nonlinear, optional SymPy reference")
    k.add_argument("model", help=MODEL_HELP)
    k.add_argument("--reference", action="store_true",
                   help="also compare with SymPy's KanesMethod (slow beyond a few DOF)")
    k.add_argument("--json", action="store_true", help=JSON_HELP)
    k.set_defaults(func=cmd_check)
    from .reduce import add_reduce_parser
    add_reduce_parser(sub)
    n = sub.add_parser("new", help="print a commented starter model file (or write it with "
                                   "--out)")
    n.add_argument("name", nargs="?", help="the model's name (default my_<kind>)")
    n.add_argument("--kind", default="pendulum", choices=STARTER_KINDS,
                   help="pendulum: a damped pendulum with a load, an output and base motion; "
                        "chain: three carts on springs and dampers on a shaker; rod: an "
                        "elastic blade turning about z")
    n.add_argument("--out", help="write the file here instead of printing it")
    n.add_argument("--force", action="store_true", help="let --out overwrite an existing file")
    n.set_defaults(func=cmd_new)
    i = sub.add_parser("info", help="coordinates, parameters and tree of a model")
    i.add_argument("model", help=MODEL_HELP)
    i.add_argument("--json", action="store_true", help=JSON_HELP)
    i.set_defaults(func=cmd_info)
    for command in sub.choices.values():   # progress of long work (derive, compile, fits)
        command.add_argument("--quiet", action="store_true",
                             help="no progress lines on stderr")
        command.add_argument("--progress", action="store_true",
                             help="progress lines on stderr even when it is not a terminal")
    ap.command_names = tuple(sub.choices)
    return ap


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    ArgumentParser.json_errors = "--json" in argv
    parser = build_parser()
    # the command an error belongs to, for the JSON error object (before argparse reads it)
    output.current_command = next((a for a in argv if not a.startswith("-")), None)
    if output.current_command not in parser.command_names:
        output.current_command = None
    try:
        try:
            args = parser.parse_args(argv)
        finally:
            ArgumentParser.json_errors = False
        as_json = bool(getattr(args, "json", False))
        from ..progress import enable
        previous = enable(not args.quiet and (args.progress or sys.stderr.isatty()))
        try:
            return _run(args, as_json)
        finally:
            enable(previous)
    finally:
        output.current_command = None


def _run(args, as_json):
    try:
        args.func(args)
    except Reported as exc:       # the JSON result holds the failure already
        report_error(str(exc), False)
        return 1
    except KanegenError as exc:   # BuildError included: its text carries the compiler output
        report_error(str(exc), as_json)
        return 1
    except BrokenPipeError:  # output piped into head & co.: stop quietly
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:        # a file given on the command line: name it, one line
        where = f"{exc.filename}: " if exc.filename else ""
        report_error(f"{where}{exc.strerror or exc}", as_json)
        return 1
    except KeyboardInterrupt:
        report_error("nothing half-written is left in the build cache", as_json, "interrupted")
        return 130
    except Exception as exc:    # a bug, not bad input: still one line, and how to see more
        import os
        if os.environ.get("KANEGEN_DEBUG"):
            raise
        report_error(f"{type(exc).__name__}: {exc} -- this is a bug; rerun with "
                     "KANEGEN_DEBUG=1 for the traceback and report it", as_json,
                     "internal error")
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
