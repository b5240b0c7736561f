"""The rigid-tree emitter: Kane's equations in tree form -> the model header, the driver with
the input laws, the Cython wrapper, the package and the readable listing."""
from __future__ import annotations

import json
from string import Template

import sympy as sp

from ..derive.kane import FORCE_KINDS, JOINT_FORCE_KINDS, KaneEquations
from ..derive.kinematics import coordinate_symbols
from ..model.expressions import c_comment, safe_file_label
from .printer import (
    KanegenCPrinter,
    cse_block,
    header_lines,
    include_lines,
    load_template,
    parameter_locals,
    provenance,
    template_snippets,
    used_symbols,
)


def law_call(law, snippets, printer, time, d1, d2, table_name=None):
    if law.kind == "table":
        return snippets["table_law_call"].substitute(time=time, table=table_name,
                                                     n=len(law.table_t), d1=d1, d2=d2).strip()
    args = ", ".join(printer.doprint(a) for a in law.args.values())
    return snippets["law_call"].substitute(kind=law.kind, time=time, args=args, d1=d1,
                                           d2=d2).strip()


def law_text(law) -> str:
    if law.kind == "table":
        return f"table of {len(law.table_t)} samples"
    return f"{law.kind}(" + ", ".join(f"{k}={v}" for k, v in law.args.items()) + ")"


def input_blocks(model, sn, pr_real):
    """C text of the input laws, their tables and breakpoints (shared by both model kinds)."""
    gm, used = model.ground_motion, used_symbols

    def param_locals(names):
        return parameter_locals(sn, model, names)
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
            index=i, name=lname, call=law_call(law, sn, pr_real, "t", "d1", "d2", lname))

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


JOINT_FORCE_ROWS = JOINT_FORCE_KINDS   # the rows of joint_forces (KG_NJOINT in model.h.tmpl)


def _joint_kinematics_locals(eqs, sn, pr_real, free_index) -> tuple:
    """C locals of the joint kinematics: the parameters they use, each prescribed coordinate
    from its law (value, rate, acceleration) and the free coordinates and speeds they use."""
    model = eqs.model
    all_joint = []
    for jk in eqs.joints:
        all_joint += list(jk.E) + list(jk.r) + list(jk.S) + list(jk.v_prescribed) + list(jk.c)
    for b in model.bodies:
        for d in b.dofs:
            if d.prescribed is not None:
                all_joint += list(d.prescribed.args.values())
    used_j = used_symbols(all_joint)
    param_locals_j = parameter_locals(sn, model, used_j)
    presc_lines = ""
    for b in model.bodies:
        for d in b.dofs:
            if d.prescribed is not None:
                call = law_call(d.prescribed, sn, pr_real, "t", f"u_{d.name}", f"ud_{d.name}",
                                table_name=d.name)
                presc_lines += sn["prescribed_local"].substitute(name=d.name, call=call,
                                                                 law=law_text(d.prescribed))
    coord_lines = _coordinate_locals(eqs, sn, used_j, free_index, "speed_local_masked")
    return param_locals_j, presc_lines, coord_lines


def _coordinate_locals(eqs, sn, used, free_index, speed_snippet) -> str:
    """Locals for the coordinates and speeds a block of code uses (``speed_snippet``: how a
    speed is read, masked for the joint kinematics or plain for the joint forces)."""
    lines = ""
    for c in eqs.coordinates:
        q, u, _ = coordinate_symbols(c)
        if q.name in used:
            lines += sn["coordinate_local"].substitute(name=c, index=free_index[c])
        if u.name in used:
            lines += sn[speed_snippet].substitute(name=c, index=free_index[c])
    return lines


def _body_kinematics_blocks(eqs, sn, pr) -> str:
    """C text of each body's joint kinematics after CSE: rotation E, joint offset r (m),
    motion subspace S (column by column), prescribed joint velocity and velocity-product c."""
    blocks = ""
    for k, (b, jk) in enumerate(zip(eqs.model.bodies, eqs.joints, strict=False)):
        fields = [("E", list(jk.E)), ("r", list(jk.r)), ("vp", list(jk.v_prescribed)),
                  ("c", list(jk.c))]
        # S stored column by column: S[6*c + row]
        S_flat = [jk.S[row, col] for col in range(jk.S.shape[1]) for row in range(6)]
        fields.insert(2, ("S", S_flat))
        flat = [e for _, lst in fields for e in lst]
        lines, reduced, _ = cse_block(flat, pr, sn)
        blocks += sn["body_open"].substitute(number=k + 1, name=b.name, parent=b.parent,
                                             joint=b.joint,
                                             dofs=" ".join(d.name for d in b.dofs) or "no DOF")
        blocks += "".join(lines)
        pos = 0
        for fname, lst in fields:
            for i in range(len(lst)):
                if reduced[pos] != 0:          # zeros are set once (joint_kinematics' memset)
                    blocks += sn["body_assign"].substitute(field=fname, body=k, k=i,
                                                           expr=pr.doprint(reduced[pos]))
                pos += 1
        blocks += sn["body_close"].template
    return blocks


def _mass_property_lines(eqs, sn, pr) -> tuple:
    """Parameter locals and assignments of each body's mass (kg), first moment h (kg m) and
    inertia Io about the body origin (kg m^2)."""
    inertia_exprs = []
    for bi in eqs.inertia:
        inertia_exprs += [bi.mass] + bi.h + bi.Io
    param_locals_i = parameter_locals(sn, eqs.model, used_symbols(inertia_exprs))
    inertia_lines = ""
    for k, bi in enumerate(eqs.inertia):
        inertia_lines += sn["assign"].substitute(lhs=f"mass[{k}]", expr=pr.doprint(bi.mass))
        for a in range(3):           # zeros are set once (body_inertia's memset)
            if bi.h[a] != 0:
                inertia_lines += sn["assign"].substitute(lhs=f"h[{k}][{a}]",
                                                         expr=pr.doprint(bi.h[a]))
        for a in range(9):
            if bi.Io[a] != 0:
                inertia_lines += sn["assign"].substitute(lhs=f"Io[{k}][{a}]",
                                                         expr=pr.doprint(bi.Io[a]))
    return param_locals_i, inertia_lines


def _joint_force_lines(eqs, sn, pr, free_index) -> tuple:
    """The joint forces by kind (N or N m per coordinate): the parameter, coordinate and speed
    locals they use, their assignments, and the names they use."""
    jf_exprs = [e for kind in JOINT_FORCE_ROWS for e in eqs.joint_forces[kind]]
    used_f = used_symbols(jf_exprs)
    param_locals_f = parameter_locals(sn, eqs.model, used_f)
    coord_u_lines = _coordinate_locals(eqs, sn, used_f, free_index, "speed_local")
    jf_lines = ""
    for r_i, kind in enumerate(JOINT_FORCE_ROWS):
        for i, e in enumerate(eqs.joint_forces[kind]):
            if e != 0 and kind == "generalized":   # which elements the row sums (names only)
                names = [gf.name for gf in eqs.model.generalized_forces
                         if gf.coordinate == eqs.coordinates[i]]
                jf_lines += f"    /* generalized forces {c_comment(', '.join(names))} */\n"
            if e != 0:                          # zeros are set once (joint_forces' memset)
                jf_lines += sn["assign"].substitute(lhs=f"out[{r_i}][KG_Q_{eqs.coordinates[i]}]",
                                                    expr=pr.doprint(e))
    return param_locals_f, coord_u_lines, jf_lines, used_f


def kink_energy(d, q, effects) -> sp.Expr:
    """The potential (J) of a coordinate's backlash and bilinear spring: spring and gap
    together store k/2 deadzone(x, g/2)^2, x = q - rest, of which the spring's k x^2 / 2 is
    counted already, so the gap adds k/2 (c^2 - 2 x c), c = clip(x, -g/2, g/2) (its force
    +k c is minus its derivative); the bilinear spring stores dk/2 min(x, 0)^2."""
    x = q - d.rest
    out = sp.Integer(0)
    if "backlash" in effects and d.gap != 0:
        c = sp.Min(sp.Max(x, -d.gap / 2), d.gap / 2)
        out += d.stiffness * (c ** 2 - 2 * x * c) / 2
    if "bilinear_stiffness" in effects:
        out += d.bilinear_stiffness * sp.Min(x, 0) ** 2 / 2
    return out


def _spring_energy_and_rest(eqs, sn, pr, free_index, used_f) -> tuple:
    """The joint springs' energy (J) with the coordinate locals it uses, and the rest
    positions of the free coordinates with their parameter locals."""
    model = eqs.model
    spring_energy = sp.Integer(0)
    rest_lines = ""
    rest_exprs = []
    for d in [d for b in model.bodies for d in b.dofs if d.prescribed is None]:
        q = coordinate_symbols(d.name)[0]
        spring_energy += d.stiffness * (q - d.rest) ** 2 / 2
        if "cubic_stiffness" in model.effects:
            spring_energy += d.cubic_stiffness * (q - d.rest) ** 4 / 4
        spring_energy += kink_energy(d, q, model.effects)
        rest_exprs.append(d.rest)
        if d.rest != 0:                         # zeros are set once (rest_position's memset)
            rest_lines += sn["assign"].substitute(lhs=f"q[KG_Q_{d.name}]", expr=pr.doprint(d.rest))
    param_locals_r = parameter_locals(sn, model, used_symbols(rest_exprs))
    used_e = used_symbols([spring_energy])
    coord_q_lines = "".join(sn["coordinate_local"].substitute(name=c, index=free_index[c])
                            for c in eqs.coordinates
                            if coordinate_symbols(c)[0].name in used_e)
    if not used_e <= used_f | {coordinate_symbols(c)[0].name for c in eqs.coordinates}:
        raise AssertionError("spring energy uses parameters the joint forces do not")
    return spring_energy, coord_q_lines, param_locals_r, rest_lines


def _load_and_base_lines(model, sn, pr, pr_real) -> tuple:
    """C text of the loads (application point in m, direction, axes) with their parameter
    locals, and of the base motion: base acceleration and gravity (m/s^2)."""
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
    load_lines = parameter_locals(sn, model, used_symbols(load_exprs)) + load_lines
    g = model.gravity if "gravity" in model.effects else (0, 0, 0)
    base_lines = ""
    n_in = len(model.inputs)
    gm = model.ground_motion
    for a in range(3):
        acc = sp.sympify(gm.direction[a]) * sp.Symbol("GROUND_ACC") if gm else sp.Integer(0)
        base_lines += sn["assign"].substitute(
            lhs=f"a_base[{a}]", expr=pr.doprint(acc).replace("GROUND_ACC", f"inputs[{n_in - 1}]"))
    for a in range(3):
        base_lines += sn["assign"].substitute(lhs=f"g[{a}]", expr=pr.doprint(sp.sympify(g[a])))
    param_locals_b = parameter_locals(sn, model, used_symbols(list(g)))
    return load_lines, param_locals_b, base_lines


def render_rigid(eqs) -> dict:
    """The generated files of a rigid-body model."""
    model = eqs.model
    name = model.name
    sn = template_snippets()
    params = list(model.parameters)
    pr = KanegenCPrinter(params)
    pr_real = KanegenCPrinter(params, real=True)
    header = header_lines(model, eqs)
    free_index = {c: i for i, c in enumerate(eqs.coordinates)}

    param_locals_j, presc_lines, coord_lines = _joint_kinematics_locals(eqs, sn, pr_real,
                                                                        free_index)
    blocks = _body_kinematics_blocks(eqs, sn, pr)
    param_locals_i, inertia_lines = _mass_property_lines(eqs, sn, pr)
    param_locals_f, coord_u_lines, jf_lines, used_f = _joint_force_lines(eqs, sn, pr, free_index)
    spring_energy, coord_q_lines, param_locals_r, rest_lines = _spring_energy_and_rest(
        eqs, sn, pr, free_index, used_f)
    load_lines, param_locals_b, base_lines = _load_and_base_lines(model, sn, pr, pr_real)
    tables, input_laws, bp_lines, n_break = input_blocks(model, sn, pr_real)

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
    files.update(driver_and_package(
        eqs, subs, header, (tables, input_laws, bp_lines, n_break), single_pass,
        include_lines(name, "kg_equations.h"), model_metadata(eqs), listing(eqs)))
    return files


def dof_runs(dof_parent) -> list:
    """For each coordinate, the first of the run of consecutive coordinates (each the parent
    of the next) that ends at it: the L^T D L walks a coordinate's ancestors a run at a time
    (kg_tree.h)."""
    runs = []
    for i, parent in enumerate(dof_parent):
        runs.append(runs[parent] if i > 0 and parent == i - 1 else i)
    return runs


def driver_and_package(eqs, subs, header, inputs, single_pass, includes, metadata,
                       listing_text) -> dict:
    """The files every model has besides its own ``<model>_model.h``: ``<model>.h`` (sizes,
    tree arrays, input laws), ``<model>.c`` (the real kernels, the extension ``_kernels``),
    ``<model>_cs.c`` (the complex-step copy, the extension ``_kernels_cs``), metadata.json
    (names, defaults, units, provenance: read at load time, not compiled), the package's
    __init__ and the equations listing. The generic kg_*.h headers are not copied: they are
    included from templates/ when the model is compiled."""
    model, topo = eqs.model, eqs.topology
    tables, input_laws, bp_lines, n_break = inputs
    kind_codes = {k: i for i, k in enumerate(FORCE_KINDS)}
    name = model.name
    sn = template_snippets()
    files = {f"{name}.h": Template(load_template("model.h.tmpl")).substitute(
        subs, n_bodies=topo.n_bodies, n_coordinates=eqs.n,
        n_parameters=max(len(model.parameters), 1), n_inputs_alloc=max(len(model.inputs), 1),
        n_kinds=len(eqs.kinds), single_pass=single_pass,
        kinds=", ".join(str(kind_codes[k]) for k in eqs.kinds),
        parent=", ".join(str(p - 1) for p in topo.lower_body),
        dof_start=", ".join(map(str, topo.dof_start)),
        dof_count=", ".join(map(str, topo.dof_count)),
        dof_parent=", ".join(map(str, topo.dof_parent)),
        dof_run=", ".join(map(str, dof_runs(topo.dof_parent))), tables=tables,
        input_names=", ".join(model.inputs) or "none", input_laws=input_laws,
        n_breakpoints=max(n_break, 1), breakpoint_lines=bp_lines, sources_hash="",
        parameter_indices=index_constants(
            sn, "KG_P_", list(model.parameters), [model.units.get(p, "") for p in model.parameters],
            "KG_NP_NAMED"),
        coordinate_indices=index_constants(sn, "KG_Q_", list(eqs.coordinates), None,
                                           "KG_NQ_NAMED"))}
    files[f"{name}.c"] = Template(load_template("model.c.tmpl")).substitute(
        subs, kernel_includes=includes)
    files[f"{name}_cs.c"] = Template(load_template("model_cs.c.tmpl")).substitute(
        subs, kernel_includes=includes)
    files["metadata.json"] = json.dumps(metadata, indent=1) + "\n"
    files["__init__.py"] = Template(load_template("package_init.py.tmpl")).substitute(
        subs, header_py="\n".join(f"# {h}" for h in header))
    files["equations.txt"] = Template(load_template("equations.txt.tmpl")).substitute(
        subs, header_txt="\n".join(f"# {h}" for h in header), body=listing_text)
    return files


def index_constants(sn, prefix, names, units, count_name) -> str:
    """Enumerator lines naming each parameter's (or coordinate's) index, then their count
    (so the enum is never empty)."""
    lines = "".join(sn["index_constant"].substitute(
        prefix=prefix, name=n, index=i,
        comment=f"  /* {c_comment(units[i]) or 'no unit'} */" if units is not None else "")
        for i, n in enumerate(names))
    return lines + f"    {count_name} = {len(names)}\n"


def model_metadata(eqs: KaneEquations) -> dict:
    model = eqs.model
    free = [d for b in model.bodies for d in b.dofs if d.prescribed is None]
    # a backlash's widths, for the check of parameter values given later (only in a model
    # that has one: the others' metadata stay as they were)
    gaps = {"gaps": [str(d.gap) for d in free]} if "backlash" in model.effects and any(
        d.gap != 0 for d in free) else {}
    forces = {"generalized_forces": [
        {"name": gf.name, "coordinate": gf.coordinate, "expression": str(gf.expression),
         "description": gf.description} for gf in model.generalized_forces]
    } if model.generalized_forces else {}
    return {
        "name": model.name,
        "description": model.description,
        "provenance": provenance(model),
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
        **gaps,
        **forces,
    }


def listing(eqs: KaneEquations) -> str:
    """Per-body listing of every symbolic quantity the kernel uses (sympy str form)."""
    model, topo = eqs.model, eqs.topology
    out = ["[topology]",
           "bodies: " + ", ".join(f"{k + 1} {n}" for k, n in enumerate(topo.names)),
           f"L1 (lower body) = {list(topo.lower_body)}"]
    for i, arr in enumerate(topo.lower_body_arrays(topo.depth())[1:], start=2):
        out.append(f"L{i} = {list(arr)}")
    out += ["", "[coordinates]"] + [f"{i}: {c}" for i, c in enumerate(eqs.coordinates)]
    # names and units only: the defaults are in metadata.json (a default edit changes no listing)
    out += ["", "[parameters]"] + [f"{p} ({model.units.get(p) or 'no unit'})"
                                   for p in model.parameters]
    out += ["", f"[force kinds] {', '.join(eqs.kinds)}", f"gravity = {list(model.gravity)}"]
    for b, jk, bi in zip(model.bodies, eqs.joints, eqs.inertia, strict=False):
        out += ["", f"[body {b.name}] parent {b.parent}, joint {b.joint}: "
                    + (" ".join(f"{d.name}({d.kind}{'*' if d.prescribed else ''})" for d in b.dofs)
                       or "fixed")]
        for d in b.dofs:
            if d.prescribed:
                out.append(f"prescribed {d.name} = {law_text(d.prescribed)}")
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
        terms = [f"{k}: {eqs.joint_forces[k][i]}" for k in JOINT_FORCE_ROWS
                 if eqs.joint_forces[k][i] != 0]
        out.append(f"{c}: " + ("; ".join(terms) or "none"))
    if model.loads:
        out += ["", "[loads]"]
        for ld in model.loads:
            out.append(f"{ld.name}: {ld.kind} on {ld.body} at {list(ld.point)} along "
                       f"{list(ld.direction)} ({ld.frame} axes), {law_text(ld.law)}")
    if model.ground_motion:
        gm = model.ground_motion
        out += ["", "[ground motion]",
                f"acceleration along {list(gm.direction)}: {law_text(gm.law)}"]
    return "\n".join(out) + "\n"
