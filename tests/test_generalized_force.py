"""The model-file element [[generalized_force]] -- an expression of one coordinate's q and u
acting on that coordinate -- against independent truths: the joint laws it can restate
(quadratic damper, cubic spring) and the closed form of a quadratic drag decay, SymPy's
KanesMethod on a 3-DOF tree, the large-motion model for the small-motion model that keeps it in
full, central differences for the exact Jacobian; the reader's refusals, the writer's round
trip and the edit discovery's --apply calls."""
import numpy as np
import pytest

import kanegen
from kanegen.derive.reference import lambdified
from kanegen.errors import ModelError
from kanegen.model import Model, read_model, to_toml
from kanegen.model.edits import add_generalized_force, set_parameters

# A 2 kg cart on a spring k along x: the joint laws' version (a quadratic damper c2 and a
# cubic spring k3, each gated by its effect) and the bare cart the generalized forces are
# added to (by the edit discovery's --apply calls: add_generalized_force, set_parameters).
CART = """
name = "gf_cart_law"
effects = ["large_motion", "quadratic_damping", "cubic_stiffness"]
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 800.0, unit = "N/m" }
c2 = { value = 0.0, unit = "N s^2/m^2" }
k3 = { value = 0.0, unit = "N/m^3" }
[[body]]
name = "cart"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
cart_tx = { stiffness = "k", quadratic_damping = "c2", cubic_stiffness = "k3" }
"""
BARE = CART.replace('name = "gf_cart_law"', 'name = "gf_cart"').replace(
    'effects = ["large_motion", "quadratic_damping", "cubic_stiffness"]\n', "").replace(
    'c2 = { value = 0.0, unit = "N s^2/m^2" }\nk3 = { value = 0.0, unit = "N/m^3" }\n', "").replace(
    ', quadratic_damping = "c2", cubic_stiffness = "k3"', "")

# A planar 3-DOF tree (base on a prismatic joint, an arm and a flap on revolute joints), the
# base and the arm each with generalized forces: a drag, a hardening spring about an offset and
# a weak damper through atan2; a smoothed Coulomb level; a saturating spring (atan) with a
# one-sided stop (min).
TREE = """
name = "gf_tree"
[parameters]
kb = { value = 400.0, unit = "N/m" }
cdb = { value = 30.0, unit = "N s^2/m^2" }
k3b = { value = 2e11, unit = "N/m^3" }
Fa = { value = 0.002, unit = "N m" }
[[body]]
name = "base"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = 2.0
inertia = [0.01, 0.01, 0.01]
[body.dof]
base_tx = { stiffness = "kb" }
[[body]]
name = "arm"
parent = "base"
joint = "revolute"
axis = "z"
location = [0.1, 0.0, 0.0]
mass = 0.5
mass_centre = [0.2, 0.0, 0.0]
inertia = [0.001, 0.002, 0.002]
[body.dof]
arm_rz = { stiffness = 30.0 }
[[body]]
name = "flap"
parent = "base"
joint = "revolute"
axis = "z"
location = [-0.1, 0.0, 0.0]
mass = 0.3
mass_centre = [0.0, -0.1, 0.0]
inertia = [0.0005, 0.0005, 0.0008]
[body.dof]
flap_rz = { stiffness = 10.0, damping = 0.01 }
[[generalized_force]]
name = "base_drag"
coordinate = "base_tx"
expression = "-cdb*abs(u)*u - k3b*(q - 1e-5)**3 + 0.02*atan2(u, q + 1)"
description = "air drag and a hardening mount"
[[generalized_force]]
name = "arm_friction"
coordinate = "arm_rz"
expression = "-Fa*tanh(u/0.01)"
[[generalized_force]]
name = "arm_stop"
coordinate = "arm_rz"
expression = "-0.05*atan(q/0.002) - 20*min(q + 1e-4, 0)"
"""
TREE_SMALL = TREE.replace('name = "gf_tree"', 'name = "gf_tree_small"').replace(
    "[parameters]", 'effects = ["viscous_damping"]\n[parameters]')


def _cart_with_forces(tmp_path):
    """The bare cart with the quadratic drag and the cubic spring as two generalized forces
    on one coordinate, added as the edit discovery adds them, written and read back."""
    model = Model.from_dict(__import__("tomllib").loads(BARE), "gf_cart.toml")
    model = set_parameters(model, {"c2": (0.0, "N s^2/m^2", "drag"),
                                   "k3": (0.0, "N/m^3", None)})
    model = add_generalized_force(model, "drag", "cart_tx", "-c2*abs(u)*u")
    model = add_generalized_force(model, "hardening", "cart_tx", "-k3*q**3",
                                  description='a "cubic" spring */')
    path = tmp_path / "gf_cart.toml"
    path.write_text(to_toml(model.to_dict()))
    return path


@pytest.fixture(scope="module")
def carts(build_model, tmp_path_factory):
    path = _cart_with_forces(tmp_path_factory.mktemp("gf"))
    return build_model(path.read_text(), "gf_cart"), build_model(CART, "gf_cart_law")


@pytest.fixture(scope="module")
def tree(build_model):
    return build_model(TREE, "gf_tree")


def _run(model, x0, t, params=None, **kw):
    res = kanegen.simulate(model, (t[0], t[-1]), x0=x0, t_eval=t, params=params, rtol=1e-11,
                           atol=1e-13, **kw)
    return (res.q[:, 0], res.u[:, 0]) if model.n == 1 else (res.q, res.u)


@pytest.mark.parametrize("params, x0", [
    ({"c2": 3.0}, {"cart_tx": 0.02, "cart_tx_rate": 1.5}),
    ({"k3": 4e6}, {"cart_tx": 0.03, "cart_tx_rate": -0.5}),
    ({"c2": 3.0, "k3": 4e6}, {"cart_tx": -0.03, "cart_tx_rate": 0.8})])
def test_equals_the_joint_laws_it_restates(carts, params, x0):
    """-c2 abs(u) u and -k3 q^3 as two generalized forces on the cart (always active, added)
    move it as the joint laws quadratic_damping and cubic_stiffness do, to 1e-10."""
    forces, laws = carts
    assert forces.kinds == ["velocity", "spring", "generalized"]
    t = np.linspace(0.0, 1.0, 401)
    q_f, u_f = _run(forces, x0, t, params)
    q_l, u_l = _run(laws, x0, t, params)
    np.testing.assert_allclose(q_f, q_l, rtol=0, atol=1e-10 * np.max(np.abs(q_l)))
    np.testing.assert_allclose(u_f, u_l, rtol=0, atol=1e-10 * np.max(np.abs(u_l)))
    assert np.ptp(q_l) > 0.01


def test_quadratic_drag_decay(carts):
    """No spring, -c2 abs(u) u alone: u = u0 / (1 + c2 u0 t / m), q = (m / c2) ln(1 + c2 u0 t
    / m) for u0 > 0."""
    m, c2, u0 = 2.0, 3.0, 1.5
    t = np.linspace(0.0, 2.0, 201)
    q, u = _run(carts[0], {"cart_tx": 0.0, "cart_tx_rate": u0}, t, {"k": 0.0, "c2": c2})
    s = 1 + c2 * u0 * t / m
    np.testing.assert_allclose(u, u0 / s, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(q, m / c2 * np.log(s), rtol=1e-8, atol=1e-10)


def test_tree_matches_kanes_method(tree, tmp_path):
    """The kernels' forcing and mass matrix against SymPy's KanesMethod with the generalized
    forces added there on their own (q, u its dynamic symbols), at states on both sides of the
    stop; the untouched flap has none."""
    path = tmp_path / "gf_tree.toml"
    path.write_text(TREE)
    M_ref, F_ref = lambdified(read_model(path))
    assert tree.kinds == ["velocity", "spring", "damper", "generalized"]
    rng = np.random.default_rng(7)
    p = tree.param_vector()
    for _ in range(12):
        q = rng.normal(scale=[2e-4, 2e-4, 0.05])
        u = rng.normal(scale=[0.5, 0.05, 2.0])
        F = tree.forcing(q, u, p=p)
        np.testing.assert_allclose(tree.mass_matrix(q, p), M_ref(q, p), rtol=1e-12,
                                   atol=1e-14)
        np.testing.assert_allclose(F, F_ref(q, u, 0.0, p), rtol=1e-12,
                                   atol=1e-12 * np.abs(F).max())
    terms = tree.forcing_terms(q, u)
    assert terms["generalized"][2] == 0.0
    assert terms["generalized"][0] == pytest.approx(
        -30.0 * abs(u[0]) * u[0] - 2e11 * (q[0] - 1e-5) ** 3 + 0.02 * np.arctan2(u[0], q[0] + 1),
        rel=1e-13)


def test_exact_jacobian_matches_central_differences(tree):
    """The complex-step Jacobian through abs, tanh, atan, atan2 and min of a generalized force
    (kg_kinks.h's KG_ATAN and KG_ATAN2 keep the step's derivative) against central differences
    of the real kernels, away from the stop's kink."""
    rng = np.random.default_rng(3)
    pv = tree.param_vector({"k3b": 2e9})   # the differences' error h^2 k3b stays small
    checked = 0
    while checked < 5:
        q = rng.normal(scale=[2e-4, 5e-4, 0.05])
        u = rng.normal(scale=[0.5, 0.05, 2.0])
        if abs(q[1] + 1e-4) < 2e-5:
            continue
        state = np.concatenate([q, u])
        exact = tree.jacobian(0.0, state, p=pv)
        approx = tree.jacobian(0.0, state, p=pv, exact=False)
        np.testing.assert_allclose(exact, approx, rtol=1e-5, atol=1e-6 * np.abs(exact).max())
        checked += 1


def test_small_motion_model_keeps_them_in_full(tree, build_model):
    """Without large_motion the tree keeps its generalized forces whole (as its nonlinear joint
    laws): the linear part holds their first-order terms at the equilibrium -- the same
    complex-step slopes joint_law_slopes gives --, the remainder is zero there, and a small
    motion follows the large-motion model; the linear part alone does not."""
    small = build_model(TREE_SMALL, "gf_tree_small")
    assert "large_motion" not in small.effects
    pv = small.param_vector()
    q0 = small.equilibrium(pv)
    # the hardening mount's offset moves the base: kb q = -k3b (q - 1e-5)^3
    assert 400.0 * q0[0] == pytest.approx(-2e11 * (q0[0] - 1e-5) ** 3, rel=1e-9)
    law = small.joint_law_remainder(pv)
    assert list(law.active) == [0, 1]
    kd_base = -3 * 2e11 * (q0[0] - 1e-5) ** 2
    kd_arm = -0.05 / 0.002 / (1 + (q0[1] / 0.002) ** 2)        # above the stop
    np.testing.assert_allclose(law.kd, [kd_base, kd_arm, 0.0], rtol=1e-12)
    np.testing.assert_allclose(law.cd, [0.02 / (q0[0] + 1), -0.002 / 0.01, 0.0], rtol=1e-12)
    lin = small.linearize()
    np.testing.assert_allclose(np.diag(lin.K)[:2], [400.0 - kd_base, 30.0 - kd_arm],
                               rtol=1e-9)
    assert np.max(np.abs(law(q0, np.zeros(3)))) == 0.0
    t = np.linspace(0.0, 1.0, 1001)
    x0 = {"base_tx": q0[0] + 6e-5, "arm_rz": -3e-4, "flap_rz": 1e-4}
    q_small, _ = _run(small, x0, t)
    q_large, _ = _run(tree, x0, t)
    scale = np.max(np.abs(q_large - q0), axis=0)
    err = np.max(np.abs(q_small - q_large), axis=0) / scale
    assert np.all(err < 5e-3), err
    from scipy.linalg import expm
    A, _ = lin.state_matrices()
    x = np.concatenate([small.checked(x0, 3, "q"), np.zeros(3)])
    y = np.array([expm(A * tk) @ (x - np.concatenate([q0, np.zeros(3)])) for tk in t[::50]])
    lin_err = np.max(np.abs(y[:, :2] + q0[:2] - q_large[::50, :2]), axis=0) / scale[:2]
    assert np.all(lin_err > 0.1), lin_err


GF = '\n[[generalized_force]]\nname = "drag"\ncoordinate = "cart_tx"\nexpression = "-c*u"\n'


@pytest.mark.parametrize("change, key, says", [
    (('coordinate = "cart_tx"', 'coordinate = "cart_xt"'), "generalized_force[0].coordinate",
     "unknown coordinate 'cart_xt' (did you mean 'cart_tx'?)"),
    (('coordinate = "cart_tx"', 'coordinate = "spin"'), "generalized_force[0].coordinate",
     "'spin' is prescribed"),
    (('"-c*u"', '"-c*u - d*q"'), "generalized_force[0].expression", "unknown symbol 'd'"),
    (('"-c*u"', '"-c*u - 2*spin"'), "generalized_force[0].expression",
     "'spin' is a coordinate: a generalized force sees only its own"),
    (('"-c*u"', '"-c*u^2"'), "generalized_force[0].expression", "BitXor not allowed"),
    (('"-c*u"', '"__import__(\'os\')"'), "generalized_force[0].expression",
     "cannot read expression"),
    (('"-c*u"', '"-c*foo(u)"'), "generalized_force[0].expression", "unknown function 'foo'"),
    (('"-c*u"', '"-c/(m - 2)*u"'), "generalized_force[0].expression",
     "no finite value with the parameter defaults"),
    (('"-c*u"', "true"), "generalized_force[0].expression", "expected an expression"),
    (('name = "drag"', 'name = "c"'), "generalized_force[0].name",
     "'c' is already used by a parameter"),
    (('name = "drag"', 'name = "kg_drag"'), "generalized_force[0].name", "namespace"),
    (('expression = "-c*u"', 'expression = "-c*u"\nforce = 1'), "generalized_force[0].force",
     "unknown key"),
    (('expression = "-c*u"\n', ''), "generalized_force[0].expression", "missing 'expression'"),
])
def test_errors_name_file_element_and_key(tmp_path, change, key, says):
    """Every problem of a [[generalized_force]] is one ModelError naming the file, the element
    (by its name) and the key."""
    text = BARE.replace('m = {', 'c = 1.0\nm = {') + """[[body]]
name = "wheel"
parent = "cart"
joint = "revolute"
axis = "y"
mass = 0.1
inertia = [0.001, 0.001, 0.001]
coordinates = ["spin"]
[body.dof]
spin = { prescribed = { type = "constant_rate", rate = 1.0 } }
""" + GF
    path = tmp_path / "bad_force.toml"
    path.write_text(text.replace(*change))
    with pytest.raises(ModelError) as err:
        read_model(path)
    message = str(err.value)
    element = change[1].split('"')[1] if change[0] == 'name = "drag"' else "drag"
    assert str(path) in message and "generalized force" in message, message
    assert f"'{element}'" in message, message
    assert err.value.key == key and says in message, message


def test_duplicate_names_and_a_parameter_named_q(tmp_path):
    """Two elements of one name, or a parameter q or u a force's expression would read as its
    coordinate's position or rate, are refused naming the element and the key."""
    path = tmp_path / "dup.toml"
    path.write_text(BARE.replace("m = {", "c = 1.0\nm = {") + GF + GF.replace("-c*u", "-2*u"))
    with pytest.raises(ModelError, match="generalized force name 'drag' is already used by a "
                                         "generalized force") as err:
        read_model(path)
    assert err.value.key == "generalized_force[1].name"
    path.write_text(BARE.replace("m = {", "q = 1.0\nm = {") + GF)
    with pytest.raises(ModelError, match="generalized force 'drag': the model has a parameter "
                                         "named 'q'") as err:
        read_model(path)
    assert err.value.key == "generalized_force[0].expression"


def test_a_rod_model_has_no_coordinate_for_it():
    """A model of elastic rods (modal coordinates, no joint-force rows) refuses the element."""
    from kanegen.model import model_from_dict
    rod = {"name": "r", "rod": [{"name": "rod", "length": 1, "density": 1, "area": 1,
                                 "young": 1}],
           "generalized_force": [{"name": "drag", "coordinate": "rod_u1", "expression": "-u"}]}
    with pytest.raises(ModelError, match="generalized force 'drag': generalized forces act on "
                                         "the coordinates of rigid-body models") as err:
        model_from_dict(rod)
    assert err.value.key == "generalized_force[0].coordinate"


def test_edit_refuses_a_taken_name_or_a_missing_coordinate():
    """add_generalized_force checks its name is free and its coordinate free and present."""
    model = Model.from_dict(__import__("tomllib").loads(BARE), "gf_cart.toml")
    with pytest.raises(ModelError, match="'k' is already used"):
        add_generalized_force(model, "k", "cart_tx", "-u")
    with pytest.raises(ModelError, match="did you mean 'cart_tx'"):
        add_generalized_force(model, "drag", "cart_xt", "-u")
    once = add_generalized_force(model, "drag", "cart_tx", "-u")
    assert "generalized_force" not in model.data          # the argument untouched
    with pytest.raises(ModelError, match="'drag' is already used"):
        add_generalized_force(once, "drag", "cart_tx", "-u")


def test_round_trip_through_the_writer(tmp_path):
    """read -> to_dict -> to_toml -> read gives the same model, the forces' names, coordinates,
    expressions and free-text descriptions (quotes, comment marks) included; the descriptions
    never reach the generated C, whose comment names the elements."""
    first = tmp_path / "gf_tree.toml"
    first.write_text(TREE.replace("air drag and", 'air \\"drag\\" */ and'))
    again = tmp_path / "again.toml"
    again.write_text(to_toml(Model.from_file(first).to_dict()))
    a, b = read_model(first), read_model(again)
    assert [(g.name, g.coordinate, g.expression, g.description) for g in a.generalized_forces] \
        == [(g.name, g.coordinate, g.expression, g.description) for g in b.generalized_forces]
    assert a.generalized_forces[0].description == 'air "drag" */ and a hardening mount'
    assert (a.coordinates, a.parameters, a.effects) == (b.coordinates, b.parameters, b.effects)
    from kanegen.codegen import generate
    folder = generate(b, tmp_path / "generated")
    c_text = "".join(f.read_text() for f in sorted(folder.iterdir()) if f.suffix in (".c", ".h"))
    assert "/* generalized forces arm_friction, arm_stop */" in c_text
    assert "hardening mount" not in c_text


def test_discovery_edits_load_and_act(carts, tmp_path):
    """The edit discovery's --apply: terms with their parameters added by set_parameters, the
    force by add_generalized_force, the file written and loaded; the compiled force is the
    expression's value (here on the 1-DOF cart, q and u its position and rate)."""
    path = _cart_with_forces(tmp_path)
    model = Model.from_file(path)
    terms = {"d_cart_tx_u": -0.5, "d_cart_tx_absu_u": -2.0, "d_cart_tx_sign_u": -0.3,
             "d_cart_tx_x3": -1e5}
    model = set_parameters(model, {n: (v, None, None) for n, v in terms.items()})
    model = add_generalized_force(model, "d_cart_tx", "cart_tx",
                                  "d_cart_tx_u*u + d_cart_tx_absu_u*abs(u)*u + "
                                  "d_cart_tx_sign_u*tanh(u/0.01) + d_cart_tx_x3*(q - 0.001)**3")
    path.write_text(to_toml(model.to_dict()))
    compiled = kanegen.load(path, out_dir=tmp_path / "generated")
    for q, u in ((0.01, 0.3), (-0.02, -1.1)):
        want = (-800.0 * q - 0.5 * u - 2.0 * abs(u) * u - 0.3 * np.tanh(u / 0.01)
                - 1e5 * (q - 0.001) ** 3)
        assert compiled.forcing([q], [u])[0] == pytest.approx(want, rel=1e-13)



def test_six_coordinates_of_eight_terms_generate(tmp_path, capsys):
    """What discovery may write at most -- 6 coordinates, 8 terms each -- derives and renders
    one row entry per coordinate (compiled by hand: about 1 s at -O2, not here), and
    `kanegen info --json` lists the elements."""
    import json
    import time

    from kanegen.cli import main
    from kanegen.codegen import generate
    model = Model("gf_six", parameters={"m": 1.0, "k": 500.0})
    for i in range(6):
        joint, axis, c = (("prismatic", "x", f"b{i}_tx") if i % 2 == 0 else
                          ("revolute", "z", f"b{i}_rz"))
        model.add_body(f"b{i}", parent="ground" if i == 0 else f"b{i - 1}", joint=joint,
                       axis=axis, location=[0.1, 0, 0], mass="m", mass_centre=[0.1, 0, 0],
                       inertia=[0.01, 0.01, 0.01], dof={c: {"stiffness": "k"}})
    coordinates = model.describe().coordinates
    terms = ("u", "abs(u)*u", "tanh(u/0.01)", "(q - 0.001)**3", "abs(q)*q", "abs(q)", "q**5",
             "q*u")
    for c in coordinates:
        names = [f"d_{c}_{k}" for k in range(len(terms))]
        model = set_parameters(model, {n: (0.1, None, None) for n in names})
        model = add_generalized_force(model, f"d_{c}", c, " + ".join(
            f"{n}*{t}" for n, t in zip(names, terms, strict=True)))
    path = tmp_path / "gf_six.toml"
    path.write_text(to_toml(model.to_dict()))
    start = time.perf_counter()
    folder = generate(read_model(path), tmp_path / "generated")
    assert time.perf_counter() - start < 10.0
    text = (folder / "gf_six_model.h").read_text()
    assert sum(line.lstrip().startswith("out[7][") for line in text.splitlines()) == 6
    capsys.readouterr()
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [g["coordinate"] for g in info["generalized_forces"]] == coordinates
