"""Stage 5: code generation — Kane's equations -> C kernels + Cython wrapper + listing.

Writes ``<out>/<model>/``::

    <model>.c          driver: sizes, tree arrays, input laws; instantiates the kernels for
                       double and for double complex (complex-step derivatives)
    <model>_model.h    model-specific symbolic parts (joint kinematics with CSE, inertia,
                       joint forces, loads, gravity and base motion)
    kg_tree.h, kg_equations.h, kg_rhs.h, kg_laws.h   the generic tree assembly (copied from
                       templates/; kg_explicit.h instead of kg_equations.h for rod models)
    kg_integrate.h     the adaptive Dormand-Prince integrator in C (copied from templates/)
    _kernels.pyx       Cython wrapper with the model's metadata
    __init__.py        ``model`` = CompiledModel of the kernels
    equations.txt      readable per-body listing of every symbolic quantity (review diffs)

All text comes from ``templates/``; output is byte-for-byte deterministic (no set or dict
iteration on unordered data, symbols named after the model's own names, CSE per body).
"""
from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from string import Template

import sympy as sp
from sympy.printing.c import C99CodePrinter

from . import __version__
from .elastic import RodEquations, rod_metadata
from .errors import ModelError
from .expressions import c_comment, docstring_text, safe_file_label
from .kane import FORCE_KINDS, KaneEquations, derive
from .kinematics import coordinate_symbols
from .model import ModelDescription

TEMPLATE_FILES = ("kg_tree.h", "kg_equations.h", "kg_rhs.h", "kg_laws.h",
                  "kg_integrate.h")


def template_dir() -> Path:
    """The templates/ folder: beside the package in a checkout, or installed with it."""
    here = Path(__file__).resolve().parent
    for cand in (here.parent / "templates", here / "templates"):
        if (cand / "kg_tree.h").is_file():
            return cand
    raise FileNotFoundError("kanegen templates not found (expected templates/kg_tree.h)")


def load_template(name: str) -> str:
    """The text of a file in templates/."""
    return (template_dir() / name).read_text()


def _snippets() -> dict:
    text = load_template("snippets.c.tmpl")
    out, current = {}, None
    for line in text.splitlines(keepends=True):
        if line.startswith("@@ "):
            current = line[3:].strip()
            out[current] = ""
        elif current:
            out[current] += line
    return {k: Template(v) for k, v in out.items()}


class KanegenCPrinter(C99CodePrinter):
    """C printer: parameters as p_<name>, math through KG_* macros (real or complex)."""

    _MACROS = {"sin": "KG_SIN", "cos": "KG_COS", "tan": "KG_TAN", "tanh": "KG_TANH",
               "exp": "KG_EXP", "log": "KG_LOG"}

    def __init__(self, parameters, real=False):
        super().__init__({"full_prec": True})
        self.parameters = set(parameters)
        self.real = real

    def _print_Symbol(self, expr):
        name = expr.name
        if name in self.parameters:
            return f"p_{name}"
        return name

    def _print_Function(self, expr):
        fname = type(expr).__name__
        if fname in self._MACROS:
            call = fname if self.real else self._MACROS[fname]
            return f"{call}({', '.join(self._print(a) for a in expr.args)})"
        return super()._print_Function(expr)

    _print_sin = _print_cos = _print_tan = _print_tanh = _print_exp = _print_log = _print_Function

    def _print_Pow(self, expr):
        b, e = expr.base, expr.exp
        bs = self.parenthesize(b, 100)
        sqrt = "sqrt" if self.real else "KG_SQRT"
        if e == 2:
            return f"{bs}*{bs}"
        if e == 3:
            return f"{bs}*{bs}*{bs}"
        if e == -1:
            return f"1.0/{bs}"
        if e == -2:
            return f"1.0/({bs}*{bs})"
        if e == sp.Rational(1, 2):
            return f"{sqrt}({self._print(b)})"
        if e == -sp.Rational(1, 2):
            return f"1.0/{sqrt}({self._print(b)})"
        powf = "pow" if self.real else "KG_POW"
        return f"{powf}({self._print(b)}, {self._print(e)})"

    def _print_Float(self, expr):
        # shortest repr that round-trips: stable and readable
        return repr(float(expr))

    def _print_Rational(self, expr):
        return f"{float(expr.p)!r}/{float(expr.q)!r}"


def _header_lines(model: ModelDescription, eqs: KaneEquations) -> list:
    import Cython
    return [f"source: {safe_file_label(model.source)}  sha256 {model.source_hash}",
            f"kanegen {__version__}, SymPy {sp.__version__}, Cython {Cython.__version__}",
            f"{eqs.topology.n_bodies} bodies, {eqs.n} coordinates, {len(model.parameters)} "
            f"parameters, effects: {', '.join(model.effects) or 'none'}"]


def _cse_block(exprs, printer, snippets, start=0):
    """CSE over a list of expressions -> (C lines, reduced expressions, next index)."""
    def names():
        k = start
        while True:
            yield sp.Symbol(f"x{k}", real=True)
            k += 1
    gen = names()
    repl, reduced = sp.cse(exprs, symbols=gen, order="canonical")
    lines = [snippets["cse_line"].substitute(symbol=str(s), expr=printer.doprint(e))
             for s, e in repl]
    return lines, reduced, start + len(repl)


def _law_call(law, snippets, printer, time, d1, d2, table_name=None):
    if law.kind == "table":
        return snippets["table_law_call"].substitute(time=time, table=table_name,
                                                     n=len(law.table_t), d1=d1, d2=d2).strip()
    args = ", ".join(printer.doprint(a) for a in law.args.values())
    return snippets["law_call"].substitute(kind=law.kind, time=time, args=args, d1=d1,
                                           d2=d2).strip()


def _law_text(law) -> str:
    if law.kind == "table":
        return f"table of {len(law.table_t)} samples"
    return f"{law.kind}(" + ", ".join(f"{k}={v}" for k, v in law.args.items()) + ")"


def _used(exprs) -> set:
    """Names of the symbols the expressions use."""
    syms = set()
    for e in exprs:
        syms |= {s.name for s in sp.sympify(e).free_symbols}
    return syms


def _param_locals(sn, model, names) -> str:
    """C declarations of the parameters a function uses, in parameter order."""
    return "".join(sn["parameter_local"].substitute(
        name=p, index=i, unit=c_comment(model.units.get(p, "")) or "parameter")
        for i, p in enumerate(model.parameters) if p in names)


def _input_blocks(model, sn, pr_real):
    """C text of the input laws, their tables and breakpoints (shared by both model kinds)."""
    gm, used = model.ground_motion, _used

    def param_locals(names):
        return _param_locals(sn, model, names)
    # --- input laws and tables ----------------------------------------------------------
    laws = [(ld.name, ld.law) for ld in model.loads]
    if gm:
        laws.append(("ground_acceleration", gm.law))
    tables, input_laws = "", ""
    law_exprs = [a for _, law in laws for a in law.args.values()]
    used_in = used(law_exprs)
    input_laws += param_locals(used_in)
    for i, (lname, law) in enumerate(laws):
        if law.kind == "table":
            tables += sn["table"].substitute(table=lname, n=len(law.table_t),
                                             t=", ".join(repr(x) for x in law.table_t),
                                             v=", ".join(repr(x) for x in law.table_v))
        input_laws += sn["input_law"].substitute(
            index=i, name=lname, call=_law_call(law, sn, pr_real, "t", "d1", "d2", lname))

    # breakpoints of the input laws (pulse edges, sweep ends, table samples)
    bp_lines, n_break, bp_exprs = "", 0, []
    for _lname, law in laws:
        times = []
        if law.kind in ("pulse", "sweep"):
            times = [law.args["start"], law.args["start"] + law.args["duration"]]
        elif law.kind == "table":
            times = [sp.Float(x) for x in law.table_t]
        for tt in times:
            bp_exprs.append(tt)
            bp_lines += sn["assign"].substitute(lhs="out[n++]", expr=pr_real.doprint(tt))
            n_break += 1
    used_bp = used(bp_exprs)
    bp_lines = param_locals(used_bp) + bp_lines

    return tables, input_laws, bp_lines, n_break


def _includes(name: str, public: str) -> str:
    return (f'#include "kg_tree.h"\n#include "{name}_model.h"\n#include "{public}"\n'
            '#include "kg_rhs.h"')


def render(eqs) -> dict:
    """All generated files of one model as {file name: text}; the wrapper records the hash
    of them all (:func:`sources_hash`)."""
    files = render_rods(eqs) if isinstance(eqs, RodEquations) else _render_rigid(eqs)
    files["_kernels.pyx"] = _SOURCES_LINE.sub(f'SOURCES_SHA256 = "{_hash_files(files)}"',
                                              files["_kernels.pyx"])
    return files


def _render_rigid(eqs) -> dict:
    """The generated files of a rigid-body model."""
    model = eqs.model
    name = model.name
    sn = _snippets()
    params = list(model.parameters)
    pr = KanegenCPrinter(params)
    pr_real = KanegenCPrinter(params, real=True)
    header = _header_lines(model, eqs)
    free_index = {c: i for i, c in enumerate(eqs.coordinates)}

    used = _used

    def param_locals(names):
        return _param_locals(sn, model, names)

    # --- joint kinematics ---------------------------------------------------------------
    all_joint = []
    for jk in eqs.joints:
        all_joint += list(jk.E) + list(jk.r) + list(jk.S) + list(jk.v_prescribed) + list(jk.c)
    for b in model.bodies:
        for d in b.dofs:
            if d.prescribed is not None:
                all_joint += list(d.prescribed.args.values())
    used_j = used(all_joint)
    param_locals_j = param_locals(used_j)
    presc_lines = ""
    for b in model.bodies:
        for d in b.dofs:
            if d.prescribed is not None:
                q, u, ud = coordinate_symbols(d.name)
                call = _law_call(d.prescribed, sn, pr_real, "t", f"u_{d.name}", f"ud_{d.name}",
                                 table_name=d.name)
                presc_lines += sn["prescribed_local"].substitute(name=d.name, call=call,
                                                                 law=_law_text(d.prescribed))
    coord_lines = ""
    coord_u_lines = ""
    for c in eqs.coordinates:
        q, u, _ = coordinate_symbols(c)
        if q.name in used_j:
            coord_lines += sn["coordinate_local"].substitute(name=c, index=free_index[c])
        if u.name in used_j:
            coord_lines += sn["speed_local_masked"].substitute(name=c, index=free_index[c])
    blocks = ""
    for k, (b, jk) in enumerate(zip(model.bodies, eqs.joints, strict=False)):
        fields = [("E", list(jk.E)), ("r", list(jk.r)), ("vp", list(jk.v_prescribed)),
                  ("c", list(jk.c))]
        # S stored column by column: S[6*c + row]
        S_flat = [jk.S[row, col] for col in range(jk.S.shape[1]) for row in range(6)]
        fields.insert(2, ("S", S_flat))
        flat = [e for _, lst in fields for e in lst]
        lines, reduced, _ = _cse_block(flat, pr, sn)
        parent = b.parent
        blocks += sn["body_open"].substitute(number=k + 1, name=b.name, parent=parent,
                                             joint=b.joint,
                                             dofs=" ".join(d.name for d in b.dofs) or "no DOF")
        blocks += "".join(lines)
        pos = 0
        for fname, lst in fields:
            for i in range(len(lst)):
                blocks += sn["body_assign"].substitute(field=fname, body=k, k=i,
                                                       expr=pr.doprint(reduced[pos]))
                pos += 1
        blocks += sn["body_close"].template

    # --- mass properties ----------------------------------------------------------------
    inertia_exprs = []
    for bi in eqs.inertia:
        inertia_exprs += [bi.mass] + bi.h + bi.Io
    used_i = used(inertia_exprs)
    param_locals_i = param_locals(used_i)
    inertia_lines = ""
    for k, bi in enumerate(eqs.inertia):
        inertia_lines += sn["assign"].substitute(lhs=f"mass[{k}]", expr=pr.doprint(bi.mass))
        for a in range(3):
            inertia_lines += sn["assign"].substitute(lhs=f"h[{k}][{a}]", expr=pr.doprint(bi.h[a]))
        for a in range(9):
            inertia_lines += sn["assign"].substitute(lhs=f"Io[{k}][{a}]", expr=pr.doprint(bi.Io[a]))

    # --- joint forces ---------------------------------------------------------------------
    jf_rows = ("spring", "damper", "friction", "cubic_spring")
    jf_exprs = [e for kind in jf_rows for e in eqs.joint_forces[kind]]
    used_f = used(jf_exprs)
    param_locals_f = param_locals(used_f)
    coord_u_lines = ""
    for c in eqs.coordinates:
        q, u, _ = coordinate_symbols(c)
        if q.name in used_f:
            coord_u_lines += sn["coordinate_local"].substitute(name=c, index=free_index[c])
        if u.name in used_f:
            coord_u_lines += sn["speed_local"].substitute(name=c, index=free_index[c])
    jf_lines = ""
    for r_i, kind in enumerate(jf_rows):
        for i, e in enumerate(eqs.joint_forces[kind]):
            jf_lines += sn["assign"].substitute(lhs=f"out[{r_i}][{i}]", expr=pr.doprint(e))

    # --- spring energy and rest positions ---------------------------------------------
    spring_energy = sp.Integer(0)
    rest_lines = ""
    rest_exprs = []
    for i, d in enumerate([d for b in model.bodies for d in b.dofs if d.prescribed is None]):
        q = coordinate_symbols(d.name)[0]
        spring_energy += d.stiffness * (q - d.rest) ** 2 / 2
        if "cubic_stiffness" in model.effects:
            spring_energy += d.cubic_stiffness * (q - d.rest) ** 4 / 4
        rest_exprs.append(d.rest)
        rest_lines += sn["assign"].substitute(lhs=f"q[{i}]", expr=pr.doprint(d.rest))
    used_r = used(rest_exprs)
    param_locals_r = param_locals(used_r)
    used_e = used([spring_energy])
    coord_q_lines = "".join(sn["coordinate_local"].substitute(name=c, index=free_index[c])
                            for c in eqs.coordinates
                            if coordinate_symbols(c)[0].name in used_e)
    if not used_e <= used_f | {coordinate_symbols(c)[0].name for c in eqs.coordinates}:
        raise AssertionError("spring energy uses parameters the joint forces do not")

    # --- loads and base motion ----------------------------------------------------------
    body_index = {b.name: k for k, b in enumerate(model.bodies)}
    load_lines = ""
    if any(ld.frame == "ground" for ld in model.loads):
        load_lines += sn["load_frames"].template
    load_exprs = []
    for i, ld in enumerate(model.loads):
        load_exprs += list(ld.point)
        load_lines += sn["load"].substitute(
            name=ld.name, kind=ld.kind, body=ld.body, frame=ld.frame,
            direction=", ".join(pr_real.doprint(sp.sympify(c)) for c in ld.direction),
            point=", ".join(pr.doprint(c) for c in ld.point), body_index=body_index[ld.body],
            rotation=f"R[{body_index[ld.body]}]" if ld.frame == "ground" else "0",
            is_torque=int(ld.kind == "torque"), index=i)
    used_l = used(load_exprs)
    load_lines = param_locals(used_l) + load_lines
    g = model.gravity if "gravity" in model.effects else (0, 0, 0)
    base_exprs = list(g)
    base_lines = ""
    n_in = len(model.inputs)
    gm = model.ground_motion
    for a in range(3):
        acc = sp.sympify(gm.direction[a]) * sp.Symbol("GROUND_ACC") if gm else sp.Integer(0)
        base_lines += sn["assign"].substitute(
            lhs=f"a_base[{a}]", expr=pr.doprint(acc).replace("GROUND_ACC", f"inputs[{n_in - 1}]"))
    for a in range(3):
        base_lines += sn["assign"].substitute(lhs=f"g[{a}]", expr=pr.doprint(sp.sympify(g[a])))
    used_b = used(base_exprs)
    param_locals_b = param_locals(used_b)

    tables, input_laws, bp_lines, n_break = _input_blocks(model, sn, pr_real)

    hdr_c = "\n".join(f" * {h}" for h in header)
    subs = dict(name=name, header=hdr_c, source_name=safe_file_label(model.source))
    files = {}
    files[f"{name}_model.h"] = Template(load_template("model_part.h.tmpl")).substitute(
        subs, parameter_locals_joint=param_locals_j, prescribed_locals=presc_lines,
        coordinate_locals=coord_lines, body_blocks=blocks, parameter_locals_inertia=param_locals_i,
        inertia_lines=inertia_lines, parameter_locals_forces=param_locals_f,
        joint_force_lines=jf_lines, coordinate_locals_u=coord_u_lines, load_lines=load_lines,
        parameter_locals_base=param_locals_b, base_lines=base_lines,
        coordinate_locals_q=coord_q_lines, spring_energy=pr.doprint(sp.expand(spring_energy)),
        parameter_locals_rest=param_locals_r, rest_lines=rest_lines)
    velocity_kinds = {"centrifugal", "coriolis", "euler"}
    has_prescribed = any(d.prescribed is not None for b in model.bodies for d in b.dofs)
    single_pass = int(not has_prescribed or velocity_kinds <= set(eqs.kinds))
    files.update(_driver_and_package(
        eqs, subs, header, (tables, input_laws, bp_lines, n_break), single_pass,
        _includes(name, "kg_equations.h"), TEMPLATE_FILES, _metadata(eqs), listing(eqs)))
    return files


def _driver_and_package(eqs, subs, header, inputs, single_pass, includes, template_files,
                        metadata, listing_text) -> dict:
    """The files every model has: the C driver (sizes, tree arrays, input laws, the real and
    complex instantiations), the copied generic headers, the Cython wrapper with the metadata,
    the package's __init__ and the equations listing."""
    model, topo = eqs.model, eqs.topology
    tables, input_laws, bp_lines, n_break = inputs
    kind_codes = {k: i for i, k in enumerate(FORCE_KINDS)}
    files = {f"{model.name}.c": Template(load_template("model.c.tmpl")).substitute(
        subs, n_bodies=topo.n_bodies, n_coordinates=eqs.n,
        n_parameters=max(len(model.parameters), 1), n_inputs_alloc=max(len(model.inputs), 1),
        n_kinds=len(eqs.kinds), single_pass=single_pass,
        kinds=", ".join(str(kind_codes[k]) for k in eqs.kinds),
        parent=", ".join(str(p - 1) for p in topo.lower_body),
        dof_start=", ".join(map(str, topo.dof_start)),
        dof_count=", ".join(map(str, topo.dof_count)),
        dof_parent=", ".join(map(str, topo.dof_parent)), tables=tables,
        input_names=", ".join(model.inputs) or "none", input_laws=input_laws,
        n_breakpoints=max(n_break, 1), breakpoint_lines=bp_lines, kernel_includes=includes)}
    for fname in template_files:
        files[fname] = load_template(fname)
    hdr_py = "\n".join(f"# {h}" for h in header)
    pyx = Template(load_template("kernels.pyx.tmpl")).substitute(
        subs, header_py=hdr_py, metadata=_py_literal(metadata), sources_hash="")
    files["__init__.py"] = Template(load_template("package_init.py.tmpl")).substitute(
        subs, header_py=hdr_py,
        description=docstring_text(model.description) or f"Model {model.name}.")
    files["equations.txt"] = Template(load_template("equations.txt.tmpl")).substitute(
        subs, header_txt="\n".join(f"# {h}" for h in header), body=listing_text)
    files["_kernels.pyx"] = pyx
    return files


def _metadata(eqs: KaneEquations) -> dict:
    model = eqs.model
    return {
        "name": model.name,
        "description": model.description,
        "source": safe_file_label(model.source),
        "source_hash": model.source_hash,
        "kanegen_version": __version__,
        "coordinates": list(eqs.coordinates),
        "coordinate_kinds": [d.kind for b in model.bodies for d in b.dofs if d.prescribed is None],
        "coordinate_bodies": [b.name for b in model.bodies for d in b.dofs if d.prescribed is None],
        "parameters": list(model.parameters),
        "defaults": [model.parameters[p] for p in model.parameters],
        "units": [model.units.get(p, "") for p in model.parameters],
        "inputs": list(model.inputs),
        "outputs": [{"name": o.name, "body": o.body, "point": list(o.point),
                     "quantity": o.quantity, "axis": o.axis} for o in model.outputs],
        "bodies": [b.name for b in model.bodies],
        "parents": [b.parent for b in model.bodies],
        "lower_body": list(eqs.topology.lower_body),
        "kinds": list(eqs.kinds),
        "effects": list(model.effects),
        "rest": [str(d.rest) for b in model.bodies for d in b.dofs if d.prescribed is None],
        "mass_centres": [[str(c) for c in b.mass_centre] for b in model.bodies],
        "masses": [str(b.mass) for b in model.bodies],
        "inertias": [[str(e) for row in b.inertia for e in row] for b in model.bodies],
        "gravity": [str(g) for g in model.gravity],
        "stiffness": [str(d.stiffness) for b in model.bodies for d in b.dofs
                      if d.prescribed is None],
        "cubic_stiffness": [str(d.cubic_stiffness) for b in model.bodies for d in b.dofs
                            if d.prescribed is None],
    }


def _py_literal(obj) -> str:
    return json.dumps(obj, indent=4, sort_keys=False)


def listing(eqs: KaneEquations) -> str:
    """Per-body listing of every symbolic quantity the kernel uses (sympy str form)."""
    model, topo = eqs.model, eqs.topology
    out = ["[topology]",
           "bodies: " + ", ".join(f"{k + 1} {n}" for k, n in enumerate(topo.names)),
           f"L1 (lower body) = {list(topo.lower_body)}"]
    for i, arr in enumerate(topo.lower_body_arrays(topo.depth())[1:], start=2):
        out.append(f"L{i} = {list(arr)}")
    out += ["", "[coordinates]"] + [f"{i}: {c}" for i, c in enumerate(eqs.coordinates)]
    out += ["", "[parameters]"] + [f"{p} = {v!r}" for p, v in model.parameters.items()]
    out += ["", f"[force kinds] {', '.join(eqs.kinds)}", f"gravity = {list(model.gravity)}"]
    for b, jk, bi in zip(model.bodies, eqs.joints, eqs.inertia, strict=False):
        out += ["", f"[body {b.name}] parent {b.parent}, joint {b.joint}: "
                    + (" ".join(f"{d.name}({d.kind}{'*' if d.prescribed else ''})" for d in b.dofs)
                       or "fixed")]
        for d in b.dofs:
            if d.prescribed:
                out.append(f"prescribed {d.name} = {_law_text(d.prescribed)}")
        for i in range(3):
            out.append(f"E[{i}] = {[jk.E[i, j] for j in range(3)]}")
        out.append(f"r = {list(jk.r)}")
        for c, cname in enumerate(jk.free):
            out.append(f"S[{cname}] = {list(jk.S[:, c])}")
        if any(e != 0 for e in jk.v_prescribed):
            out.append(f"v_prescribed = {list(jk.v_prescribed)}")
        out.append(f"c = {list(jk.c)}")
        out.append(f"mass = {bi.mass}; h = {bi.h}")
        out.append(f"Io = {bi.Io}")
    out += ["", "[joint forces]"]
    for i, c in enumerate(eqs.coordinates):
        terms = [f"{k}: {eqs.joint_forces[k][i]}" for k in ("spring", "damper", "friction",
                                                          "cubic_spring")
                 if eqs.joint_forces[k][i] != 0]
        out.append(f"{c}: " + ("; ".join(terms) or "none"))
    if model.loads:
        out += ["", "[loads]"]
        for ld in model.loads:
            out.append(f"{ld.name}: {ld.kind} on {ld.body} at {list(ld.point)} along "
                       f"{list(ld.direction)} ({ld.frame} axes), {_law_text(ld.law)}")
    if model.ground_motion:
        gm = model.ground_motion
        out += ["", "[ground motion]",
                f"acceleration along {list(gm.direction)}: {_law_text(gm.law)}"]
    return "\n".join(out) + "\n"


def generate(model: ModelDescription, out_dir, eqs: KaneEquations | None = None) -> Path:
    """Derive and write ``out_dir/<model>/``; returns that folder. Files are replaced only
    when their content changes (keeps build caches and timestamps stable).

    Refuses (:class:`~kanegen.errors.ModelError`) to write into a folder kanegen did not
    write, and into an installed bundled model's folder from any file but that model's own.
    """
    folder = Path(out_dir) / model.name
    check_output_folder(folder, model)
    eqs = eqs or derive(model)
    files = render(eqs)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for fname in sorted(files):
            path = folder / fname
            data = files[fname]
            if not path.exists() or path.read_text() != data:
                path.write_text(data)
    except OSError as exc:
        raise ModelError(f"cannot write the generated sources into {folder}: "
                         f"{exc.strerror or exc}", model.source) from None
    return folder


GENERATED_MARK = "generated by kanegen"


def written_by_kanegen(folder) -> bool:
    """True if ``folder`` holds a model kanegen generated (its wrapper carries the mark)."""
    pyx = Path(folder) / "_kernels.pyx"
    try:
        with open(pyx, encoding="utf-8", errors="replace") as fh:
            head = fh.read(400)
    except OSError:
        return False
    return GENERATED_MARK in head


def check_output_folder(folder: Path, model: ModelDescription):
    """The checks :func:`generate` makes before writing ``folder``."""
    if folder.exists() and not folder.is_dir():
        raise ModelError(f"{folder} exists and is not a folder; choose another output folder",
                         model.source)
    if folder.is_dir() and any(folder.iterdir()) and not written_by_kanegen(folder):
        raise ModelError(f"{folder} exists and was not written by kanegen; refusing to write "
                         "into it (choose another output folder)", model.source)
    from .models import model_path
    for installed in installed_generated_dirs():
        if folder.resolve().parent == installed:
            own = model_path(model.name).resolve()
            if Path(model.source).resolve() != own:
                raise ModelError(f"{folder} is the installed bundled model '{model.name}'; only "
                                 f"its own model file ({own.name}) is generated there. Generate "
                                 "into another folder (--out) or rename the model",
                                 model.source)


def installed_generated_dirs() -> list:
    """The folders bundled models are imported from (the package's ``generated``)."""
    try:
        import kanegen.generated as gen
    except ImportError:
        return []
    return [Path(p).resolve() for p in gen.__path__]


def _source_files(folder: Path) -> list:
    return [path for path in sorted(Path(folder).iterdir())
            if path.suffix in (".c", ".h", ".pyx", ".py", ".txt") and path.is_file()
            and path.name != "_kernels.c"]  # _kernels.c is Cython's output, not ours


def code_hash(folder) -> str:
    """sha256 over the generated sources of a model folder (the build cache key)."""
    h = hashlib.sha256()
    for path in _source_files(folder):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


_SOURCES_LINE = re.compile(r'^SOURCES_SHA256 = "[0-9a-f]*"$', re.M)


def _hash_files(files: dict) -> str:
    """sha256 of a model's generated files (name -> text) with the wrapper's own
    ``SOURCES_SHA256`` line blanked: the value that line records."""
    h = hashlib.sha256()
    for fname in sorted(files):
        text = files[fname]
        if fname == "_kernels.pyx":
            text = _SOURCES_LINE.sub('SOURCES_SHA256 = ""', text)
        h.update(fname.encode() + b"\0" + text.encode() + b"\0")
    return h.hexdigest()


def sources_hash(folder) -> str:
    """The sources hash of a generated model folder as it is on disk now: equal to the
    compiled extension's ``SOURCES_SHA256`` when the extension was built from these sources."""
    return _hash_files({p.name: p.read_text(errors="replace") for p in _source_files(folder)
                        if p.suffix != ".txt" or p.name == "equations.txt"})


# ----------------------------------------------------------------------------------------
# Explicit equations (elastic rods, kanegen.elastic)
# ----------------------------------------------------------------------------------------
# above this many characters of kernel code, the rod header asks GCC for -O1 (see snippets)
LARGE_EXPLICIT_HEADER = 200_000
ROD_TEMPLATE_FILES = ("kg_tree.h", "kg_explicit.h", "kg_rhs.h", "kg_laws.h",
                      "kg_integrate.h")


def render_rods(eqs: RodEquations) -> dict:
    """Generated files of a rod model: the same driver, wrapper and package as a rigid model,
    with the explicit model header ``rod_model.h.tmpl`` and ``kg_explicit.h``."""
    model = eqs.model
    name = model.name
    sn = _snippets()
    params = list(model.parameters)
    pr = KanegenCPrinter(params)
    pr_real = KanegenCPrinter(params, real=True)
    header = _header_lines(model, eqs)
    cidx = {c: i for i, c in enumerate(eqs.coordinates)}
    n = eqs.n

    def param_locals(names):
        return _param_locals(sn, model, names)

    tip_names = {sym.name: (sym, e) for sym, e in eqs.intermediates.items()}

    def locals_for(exprs, accelerations=False):
        names = _used(exprs)
        tips = ""
        for tname in sorted(names & set(tip_names)):
            sym, e = tip_names[tname]
            names |= _used([e])
            tips += sn["tip_local"].substitute(name=tname, expr=pr.doprint(e) if e != 0 else "0")
        presc = ""
        for cname, law in eqs.prescribed:
            q, u, ud = coordinate_symbols(cname)
            if {q.name, u.name, ud.name} & names:
                names |= _used(law.args.values())
                call = _law_call(law, sn, pr_real, "t", f"u_{cname}", f"ud_{cname}")
                presc += sn["rod_prescribed_local"].substitute(name=cname, call=call,
                                                               law=_law_text(law))
        text = param_locals(names) + presc
        for c in eqs.coordinates:
            q, u, ud = coordinate_symbols(c)
            if q.name in names:
                text += sn["coordinate_local"].substitute(name=c, index=cidx[c])
            if u.name in names:
                text += sn["speed_local"].substitute(name=c, index=cidx[c])
            if accelerations and ud.name in names:
                text += sn["acceleration_local"].substitute(name=c, index=cidx[c])
        return text + tips

    def body(exprs, targets, accelerations=False):
        """Locals, CSE lines and assignments ``target = expr`` for one C function."""
        keep = [(t, e) for t, e in zip(targets, exprs, strict=False) if e != 0]
        lines, reduced, _ = _cse_block([e for _, e in keep], pr, sn)
        text = locals_for([e for _, e in keep], accelerations) + "".join(lines)
        for (t, _), e in zip(keep, reduced, strict=False):
            text += sn["assign"].substitute(lhs=t, expr=pr.doprint(e))
        return text

    mass_keys = sorted(eqs.mass_matrix)
    mass_body = body([eqs.mass_matrix[k] for k in mass_keys],
                     [f"M[{r * n + s}]" for r, s in mass_keys])
    for r, s in mass_keys:
        if r != s:
            mass_body += sn["assign"].substitute(lhs=f"M[{s * n + r}]", expr=f"M[{r * n + s}]")
    f_exprs, f_targets = [], []
    for k, kind in enumerate(eqs.kinds):
        for r, e in enumerate(eqs.forcing[kind]):
            f_exprs.append(e)
            f_targets.append(f"terms[{k * n + r}]")
    forcing_body = body(f_exprs, f_targets)
    s_exprs, s_targets = [], []
    for i, (pos, R, vel, acc) in enumerate(eqs.body_states):
        for arr, vals in (("pos", pos), ("R", R), ("vel", vel), ("acc", acc)):
            for a, e in enumerate(vals):
                s_exprs.append(e)
                s_targets.append(f"{arr}[{i}][{a}]")
    states_zero = "".join(sn["assign"].substitute(lhs=t, expr="0")
                          for t, e in zip(s_targets, s_exprs, strict=False) if e == 0)
    states_body = states_zero + body(s_exprs, s_targets, accelerations=True)
    energy_body = "".join(sn["assign"].substitute(lhs=f"out[{i}]", expr="0")
                          for i, e in enumerate(eqs.energy) if e == 0)
    energy_body += body(list(eqs.energy), [f"out[{i}]" for i in range(3)])

    tables, input_laws, bp_lines, n_break = _input_blocks(model, sn, pr_real)
    hdr_c = "\n".join(f" * {h}" for h in header)
    subs = dict(name=name, header=hdr_c, source_name=safe_file_label(model.source))
    files = {}
    bodies = dict(mass_body=mass_body, forcing_body=forcing_body, states_body=states_body,
                  energy_body=energy_body)
    size = sum(len(v) for v in bodies.values())
    optimize = (sn["optimize_o1"].substitute(kb=size // 1000)
                if size > LARGE_EXPLICIT_HEADER else "")
    files[f"{name}_model.h"] = Template(load_template("rod_model.h.tmpl")).substitute(
        subs, optimize=optimize, **bodies)
    metadata = _metadata(eqs)
    metadata["rods"] = rod_metadata(eqs)
    files.update(_driver_and_package(
        eqs, subs, header, (tables, input_laws, bp_lines, n_break), 0,
        _includes(name, "kg_explicit.h"), ROD_TEMPLATE_FILES, metadata, rod_listing(eqs)))
    return files


def rod_listing(eqs: RodEquations) -> str:
    """Readable listing of a rod model: mode families with their integrals, then every
    non-zero mass-matrix entry and generalized force by coordinate and kind."""
    from .elastic import FAMILY_DOC, section_kinematics
    model = eqs.model
    v_rel, a_rel = section_kinematics()
    out = ["[rods]"]
    for r in eqs.rods:
        rod = r.body.elastic
        out += [f"{r.body.name}: parent {r.body.parent}, length {rod.length}, offset {rod.offset}, "
                f"rho A = {rod.mass_per_length}, EA = {rod.young * rod.area}, "
                f"beta = {rod.damping}, "
                f"fields {rod.fields}, rotation {_law_text(r.body.dofs[0].prescribed)}",
                f"  modes: {r.family.name}, i = {list(r.family.indices)}: "
                f"{FAMILY_DOC[r.family.name]}",
                f"  int phi = {r.family.P}", f"  int xi phi = {r.family.X}",
                f"  phi(1) = {r.family.tip}",
                f"  int phi phi = {r.family.N}", f"  int phi' phi' = {r.family.D}"]
    out += ["", "[section kinematics, rod axes, relative to the base point]",
            f"v_rel = {list(v_rel)}", f"a_rel = {list(a_rel)}"]
    out += ["", "[coordinates]"] + [f"{i}: {c}" for i, c in enumerate(eqs.coordinates)]
    out += ["", "[named values]"] + [f"{s} = {e}" for s, e in eqs.intermediates.items() if e != 0]
    out += ["", "[parameters]"] + [f"{p} = {v!r}" for p, v in model.parameters.items()]
    out += ["", f"[force kinds] {', '.join(eqs.kinds)}", "", "[mass matrix, upper triangle]"]
    for (r, s) in sorted(eqs.mass_matrix):
        out.append(f"M[{eqs.coordinates[r]}, {eqs.coordinates[s]}] = {eqs.mass_matrix[(r, s)]}")
    out += ["", "[generalized forces]"]
    for i, c in enumerate(eqs.coordinates):
        for kind in eqs.kinds:
            if eqs.forcing[kind][i] != 0:
                out.append(f"{c} {kind}: {eqs.forcing[kind][i]}")
    out += ["", "[energy]", f"kinetic = {eqs.energy[0]}", f"gravity = {eqs.energy[1]}",
            f"strain = {eqs.energy[2]}"]
    if model.loads:
        out += ["", "[loads]"]
        for ld in model.loads:
            out.append(f"{ld.name}: force on {ld.body} at section x = {ld.point[0]} along "
                       f"{list(ld.direction)} ({ld.frame} axes), {_law_text(ld.law)}")
    return "\n".join(out) + "\n"
