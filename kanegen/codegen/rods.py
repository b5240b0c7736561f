"""The elastic-rod emitter: explicit equations (kanegen.derive.elastic) -> the rod model
header, with the rigid emitter's driver, wrapper and package."""
from __future__ import annotations

from string import Template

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
ROD_TEMPLATE_FILES = ("kg_tree.h", "kg_explicit.h", "kg_rhs.h", "kg_laws.h",
                      "kg_integrate.h")


def render_rods(eqs: RodEquations) -> dict:
    """Generated files of a rod model: the same driver, wrapper and package as a rigid model,
    with the explicit model header ``rod_model.h.tmpl`` and ``kg_explicit.h``."""
    model = eqs.model
    name = model.name
    sn = template_snippets()
    params = list(model.parameters)
    pr = KanegenCPrinter(params)
    pr_real = KanegenCPrinter(params, real=True)
    header = header_lines(model, eqs)
    cidx = {c: i for i, c in enumerate(eqs.coordinates)}
    n = eqs.n

    def param_locals(names):
        return parameter_locals(sn, model, names)

    tip_names = {sym.name: (sym, e) for sym, e in eqs.intermediates.items()}

    def locals_for(exprs, accelerations=False):
        names = used_symbols(exprs)
        tips = ""
        for tname in sorted(names & set(tip_names)):
            sym, e = tip_names[tname]
            names |= used_symbols([e])
            tips += sn["tip_local"].substitute(name=tname, expr=pr.doprint(e) if e != 0 else "0")
        presc = ""
        for cname, law in eqs.prescribed:
            q, u, ud = coordinate_symbols(cname)
            if {q.name, u.name, ud.name} & names:
                names |= used_symbols(law.args.values())
                call = law_call(law, sn, pr_real, "t", f"u_{cname}", f"ud_{cname}")
                presc += sn["rod_prescribed_local"].substitute(name=cname, call=call,
                                                               law=law_text(law))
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
        lines, reduced, _ = cse_block([e for _, e in keep], pr, sn)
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

    tables, input_laws, bp_lines, n_break = input_blocks(model, sn, pr_real)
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
    metadata = model_metadata(eqs)
    metadata["rods"] = rod_metadata(eqs)
    files.update(driver_and_package(
        eqs, subs, header, (tables, input_laws, bp_lines, n_break), 0,
        include_lines(name, "kg_explicit.h"), ROD_TEMPLATE_FILES, metadata, rod_listing(eqs)))
    return files


def rod_listing(eqs: RodEquations) -> str:
    """Readable listing of a rod model: mode families with their integrals, then every
    non-zero mass-matrix entry and generalized force by coordinate and kind."""
    from ..derive.elastic import FAMILY_DOC, section_kinematics
    model = eqs.model
    v_rel, a_rel = section_kinematics()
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
                       f"{list(ld.direction)} ({ld.frame} axes), {law_text(ld.law)}")
    return "\n".join(out) + "\n"
