"""The elastic-rod emitter: explicit equations (kanegen.derive.elastic) -> the rod model
header, with the rigid emitter's driver, wrapper and package."""
from __future__ import annotations

from string import Template

import sympy as sp

from ..derive.elastic import RodEquations, rod_metadata
from ..derive.kinematics import coordinate_symbols
from ..model.expressions import safe_file_label
from .printer import (
    KanegenCPrinter,
    cse_block,
    header_lines,
    include_lines,
    load_template,
    parameter_locals,
    template_snippets,
    used_symbols,
)
from .rigid import driver_and_package, input_blocks, law_call, law_text, model_metadata

# ----------------------------------------------------------------------------------------
# Explicit equations (elastic rods, kanegen.derive.elastic)
# ----------------------------------------------------------------------------------------
# above this many characters of kernel code, the rod header asks GCC for -O1 (see snippets)
LARGE_EXPLICIT_HEADER = 200_000
class _RodKernelWriter:
    """Prints the C functions of a rod model's explicit equations: each function's locals and
    its CSE'd assignments."""

    def __init__(self, eqs: RodEquations):
        self.eqs = eqs
        self.sn = template_snippets()
        params = list(eqs.model.parameters)
        self.pr = KanegenCPrinter(params)
        self.pr_real = KanegenCPrinter(params, real=True)
        self.cidx = {c: i for i, c in enumerate(eqs.coordinates)}
        self.tip_names = {sym.name: (sym, e) for sym, e in eqs.intermediates.items()}

    def function_locals(self, exprs, accelerations=False) -> str:
        """C locals the expressions use: parameters, prescribed rotations from their laws,
        coordinates, speeds (and accelerations), then the named tip and frame-rate values."""
        eqs, sn, pr = self.eqs, self.sn, self.pr
        names = used_symbols(exprs)
        tips = ""
        for tname in sorted(names & set(self.tip_names)):
            sym, e = self.tip_names[tname]
            names |= used_symbols([e])
            tips += sn["tip_local"].substitute(name=tname, expr=pr.doprint(e) if e != 0 else "0")
        presc = ""
        for cname, law in eqs.prescribed:
            q, u, ud = coordinate_symbols(cname)
            if {q.name, u.name, ud.name} & names:
                names |= used_symbols(law.args.values())
                call = law_call(law, sn, self.pr_real, "t", f"u_{cname}", f"ud_{cname}")
                presc += sn["rod_prescribed_local"].substitute(name=cname, call=call,
                                                               law=law_text(law))
        text = parameter_locals(sn, eqs.model, names) + presc
        for c in eqs.coordinates:
            q, u, ud = coordinate_symbols(c)
            if q.name in names:
                text += sn["coordinate_local"].substitute(name=c, index=self.cidx[c])
            if u.name in names:
                text += sn["speed_local"].substitute(name=c, index=self.cidx[c])
            if accelerations and ud.name in names:
                text += sn["acceleration_local"].substitute(name=c, index=self.cidx[c])
        return text + tips

    def function_body(self, exprs, targets, accelerations=False) -> str:
        """Locals, CSE lines and assignments ``target = expr`` for one C function."""
        keep = [(t, e) for t, e in zip(targets, exprs, strict=False) if e != 0]
        lines, reduced, _ = cse_block([e for _, e in keep], self.pr, self.sn)
        text = self.function_locals([e for _, e in keep], accelerations) + "".join(lines)
        for (t, _), e in zip(keep, reduced, strict=False):
            text += self.sn["assign"].substitute(lhs=t, expr=self.pr.doprint(e))
        return text


def _rod_kernel_bodies(eqs: RodEquations, w: _RodKernelWriter) -> dict:
    """Bodies of the four model functions: the full mass matrix M (kg, the upper triangle
    computed, mirrored), the generalized forces by kind (N), the body states of the rod frames
    and the energies (J)."""
    sn, n = w.sn, eqs.n
    mass_keys = sorted(eqs.mass_matrix)
    mass_body = w.function_body([eqs.mass_matrix[k] for k in mass_keys],
                                [f"M[{r * n + s}]" for r, s in mass_keys])
    for r, s in mass_keys:
        if r != s:
            mass_body += sn["assign"].substitute(lhs=f"M[{s * n + r}]", expr=f"M[{r * n + s}]")
    f_exprs, f_targets = [], []
    for k, kind in enumerate(eqs.kinds):
        for r, e in enumerate(eqs.forcing[kind]):
            f_exprs.append(e)
            f_targets.append(f"terms[{k * n + r}]")
    forcing_body = w.function_body(f_exprs, f_targets)
    s_exprs, s_targets = [], []
    for i, (pos, R, vel, acc) in enumerate(eqs.body_states):
        for arr, vals in (("pos", pos), ("R", R), ("vel", vel), ("acc", acc)):
            for a, e in enumerate(vals):
                s_exprs.append(e)
                s_targets.append(f"{arr}[{i}][{a}]")
    states_zero = "".join(sn["assign"].substitute(lhs=t, expr="0")
                          for t, e in zip(s_targets, s_exprs, strict=False) if e == 0)
    states_body = states_zero + w.function_body(s_exprs, s_targets, accelerations=True)
    energy_body = "".join(sn["assign"].substitute(lhs=f"out[{i}]", expr="0")
                          for i, e in enumerate(eqs.energy) if e == 0)
    energy_body += w.function_body(list(eqs.energy), [f"out[{i}]" for i in range(3)])
    return dict(mass_body=mass_body, forcing_body=forcing_body, states_body=states_body,
                energy_body=energy_body)


def render_rods(eqs: RodEquations) -> dict:
    """Generated files of a rod model: the same driver, wrapper and package as a rigid model,
    with the explicit model header ``rod_model.h.tmpl`` and ``kg_explicit.h``."""
    model = eqs.model
    name = model.name
    w = _RodKernelWriter(eqs)
    sn = w.sn
    header = header_lines(model, eqs)
    bodies = _rod_kernel_bodies(eqs, w)

    tables, input_laws, bp_lines, n_break = input_blocks(model, sn, w.pr_real)
    hdr_c = "\n".join(f" * {h}" for h in header)
    subs = dict(name=name, header=hdr_c, source_name=safe_file_label(model.source))
    files = {}
    size = sum(len(v) for v in bodies.values())
    optimize = (sn["optimize_o1"].substitute(kb=size // 1000)
                if size > LARGE_EXPLICIT_HEADER else "")
    files[f"{name}_model.h"] = Template(load_template("rod_model.h.tmpl")).substitute(
        subs, optimize=optimize, **bodies)
    metadata = model_metadata(eqs)
    metadata["rods"] = rod_metadata(eqs)
    files.update(driver_and_package(
        eqs, subs, header, (tables, input_laws, bp_lines, n_break), 0,
        include_lines(name, "kg_explicit.h"), metadata, rod_listing(eqs)))
    return files


def rod_listing(eqs: RodEquations) -> str:
    """Readable listing of a rod model: mode families with their integrals, then every
    non-zero mass-matrix entry and generalized force by coordinate and kind."""
    from ..derive.elastic import section_kinematics
    from ..derive.modes import FAMILY_DOC
    model = eqs.model
    v_rel, a_rel = section_kinematics()

    def text(e):
        # the terms in SymPy's own (canonical, deterministic) order: sorting them for print
        # took half of a 100-DOF chain's generation
        return sp.sstr(e, order="none")
    out = ["[rods]"]
    for r in eqs.rods:
        rod = r.body.elastic
        out += [f"{r.body.name}: parent {r.body.parent}, length {rod.length}, offset {rod.offset}, "
                f"rho A = {rod.mass_per_length}, EA = {rod.young * rod.area}, "
                f"beta = {rod.damping}, "
                f"fields {rod.fields}, rotation {law_text(r.body.dofs[0].prescribed)}",
                f"  modes: {r.family.name}, i = {list(r.family.indices)}: "
                f"{FAMILY_DOC[r.family.name]}",
                f"  int phi = {r.family.P}", f"  int xi phi = {r.family.X}",
                f"  phi(1) = {r.family.tip}",
                f"  int phi phi = {r.family.N}", f"  int phi' phi' = {r.family.D}"]
    out += ["", "[section kinematics, rod axes, relative to the base point]",
            f"v_rel = {list(v_rel)}", f"a_rel = {list(a_rel)}"]
    out += ["", "[coordinates]"] + [f"{i}: {c}" for i, c in enumerate(eqs.coordinates)]
    out += ["", "[named values]"] + [f"{s} = {text(e)}" for s, e in eqs.intermediates.items()
                                     if e != 0]
    out += ["", "[parameters]"] + [f"{p} ({model.units.get(p) or 'no unit'})"
                                   for p in model.parameters]
    out += ["", f"[force kinds] {', '.join(eqs.kinds)}", "", "[mass matrix, upper triangle]"]
    for (r, s) in sorted(eqs.mass_matrix):
        out.append(f"M[{eqs.coordinates[r]}, {eqs.coordinates[s]}] = "
                   f"{text(eqs.mass_matrix[(r, s)])}")
    out += ["", "[generalized forces]"]
    for i, c in enumerate(eqs.coordinates):
        for kind in eqs.kinds:
            if eqs.forcing[kind][i] != 0:
                out.append(f"{c} {kind}: {text(eqs.forcing[kind][i])}")
    out += ["", "[energy]", f"kinetic = {text(eqs.energy[0])}",
            f"gravity = {text(eqs.energy[1])}", f"strain = {text(eqs.energy[2])}"]
    if model.loads:
        out += ["", "[loads]"]
        for ld in model.loads:
            out.append(f"{ld.name}: force on {ld.body} at section x = {ld.point[0]} along "
                       f"{list(ld.direction)} ({ld.frame} axes), {law_text(ld.law)}")
    return "\n".join(out) + "\n"
