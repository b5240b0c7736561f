"""The joint laws with a kink -- quadratic dampers, backlash, bilinear springs -- against
independent truths: closed-form motions of a 1-DOF slider, SymPy's KanesMethod on a 3-DOF
tree, the large-motion model for the small-motion model that keeps the laws in full, central
differences for the exact Jacobian, and the model file's check of a gap's width."""
import numpy as np
import pytest

import kanegen
from kanegen.derive.reference import lambdified
from kanegen.errors import ModelError
from kanegen.model import read_model

# A 2 kg slider on a spring (k, rest r) with the three laws, each zero by default: one
# compiled model serves every closed form below through its parameter values.
SLIDER = """
name = "slider_laws"
effects = ["large_motion", "quadratic_damping", "backlash", "bilinear_stiffness"]
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 800.0, unit = "N/m" }
r = { value = 0.005, unit = "m" }
c2 = { value = 0.0, unit = "N s^2/m^2" }
gw = { value = 0.0, unit = "m" }
dk = { value = 0.0, unit = "N/m" }
[[body]]
name = "cart"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof.cart_tx]
stiffness = "k"
rest = "r"
quadratic_damping = "c2"
gap = "gw"
bilinear_stiffness = "dk"
"""

# A planar 3-DOF tree: a base on a prismatic joint with backlash and a quadratic damper, an
# arm (revolute) with a bilinear spring and a quadratic damper, a flap (revolute) with
# backlash, a softening bilinear spring and a cubic spring.
TREE = """
name = "tree_laws"
effects = ["large_motion", "viscous_damping", "cubic_stiffness", "quadratic_damping",
           "backlash", "bilinear_stiffness"]
[parameters]
kb = { value = 400.0, unit = "N/m" }
c2b = { value = 4000.0, unit = "N s^2/m^2" }
[[body]]
name = "base"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = 2.0
inertia = [0.01, 0.01, 0.01]
[body.dof]
base_tx = { stiffness = "kb", rest = 1e-5, gap = 2e-5, quadratic_damping = "c2b" }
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
arm_rz = { stiffness = 30.0, bilinear_stiffness = 20.0, quadratic_damping = 0.5 }
[[body]]
name = "flap"
parent = "base"
joint = "revolute"
axis = "z"
location = [-0.1, 0.0, 0.0]
mass = 0.3
mass_centre = [0.0, -0.1, 0.0]
inertia = [0.0005, 0.0005, 0.0008]
[body.dof.flap_rz]
stiffness = 10.0
rest = -2e-5
gap = 4e-5
bilinear_stiffness = -4.0
damping = 0.01
cubic_stiffness = 500.0
"""
# the same tree as a small-motion model: linear kinematics, the joint laws in full
TREE_SMALL = TREE.replace('name = "tree_laws"', 'name = "tree_laws_small"').replace(
    'effects = ["large_motion", ', 'effects = [')


@pytest.fixture(scope="module")
def slider(build_model):
    return build_model(SLIDER, "slider_laws")


@pytest.fixture(scope="module")
def tree(build_model):
    return build_model(TREE, "tree_laws")


def _run(model, x0, t, params=None, **kw):
    res = kanegen.simulate(model, (t[0], t[-1]), x0=x0, t_eval=t, params=params, rtol=1e-11,
                           atol=1e-13, **kw)
    return res.q[:, 0] if model.n == 1 else res.q, res.u[:, 0] if model.n == 1 else res.u


@pytest.mark.parametrize("u0", [1.5, -1.5])
def test_quadratic_damper_decay(slider, u0):
    """No spring, c2 |u| u alone: m du/dt = -c2 |u| u, so u = u0 / (1 + c2 |u0| t / m) and
    q - q(0) = sign(u0) (m / c2) ln(1 + c2 |u0| t / m)."""
    m, c2 = 2.0, 3.0
    t = np.linspace(0.0, 2.0, 201)
    q, u = _run(slider, {"cart_tx": 0.0, "cart_tx_rate": u0}, t, {"k": 0.0, "c2": c2})
    s = 1 + c2 * abs(u0) * t / m
    np.testing.assert_allclose(u, u0 / s, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(q, np.sign(u0) * m / c2 * np.log(s), rtol=1e-8, atol=1e-10)


def test_backlash_free_motion_and_period(slider):
    """A gap of total width g centred at rest r: released at r with speed v, the mass coasts
    (no force at all inside the gap) to the edge at t = g / (2 v), swings outside the gap as
    the spring alone (half a period pi / w, w = sqrt(k / m)), crosses the whole gap at v, swings
    on the other side and coasts back: the period T = 2 pi sqrt(m / k) + 2 g / v, v = v_max the
    speed in the gap, the amplitude A = g / 2 + v / w about r."""
    m, k, r, g, v = 2.0, 800.0, 0.005, 0.02, 0.1
    w = np.sqrt(k / m)
    t1 = g / (2 * v)
    t2 = t1 + np.pi / w
    t3 = t2 + g / v
    t4 = t3 + np.pi / w
    T = t4 + g / (2 * v)
    assert T == pytest.approx(2 * np.pi * np.sqrt(m / k) + 2 * g / v, rel=1e-14)
    t = np.linspace(0.0, T, 2001)
    want = np.piecewise(t, [t < t1, (t >= t1) & (t < t2), (t >= t2) & (t < t3),
                            (t >= t3) & (t < t4), t >= t4],
                        [lambda s: v * s, lambda s: g / 2 + v / w * np.sin(w * (s - t1)),
                         lambda s: g / 2 - v * (s - t2),
                         lambda s: -g / 2 - v / w * np.sin(w * (s - t3)),
                         lambda s: -g / 2 + v * (s - t4)])
    params = {"gw": g}
    q, u = _run(slider, {"cart_tx": r, "cart_tx_rate": v}, t, params)
    np.testing.assert_allclose(q - r, want, rtol=0, atol=1e-9)
    coast = t < t1
    np.testing.assert_allclose(u[coast], v, rtol=1e-9)          # uniform inside the gap
    assert np.max(q - r) == pytest.approx(g / 2 + v / w, rel=1e-6)
    assert q[-1] - r == pytest.approx(0.0, abs=1e-9) and u[-1] == pytest.approx(v, rel=1e-7)
    # inside the gap spring and gap cancel to the last bit: no force at all
    for x in (-0.4 * g, 0.0, 0.3 * g, 0.5 * g):
        assert slider.forcing([r + x], [0.0], p=params)[0] == 0.0
    F = slider.forcing([r + g], [0.0], p=params)[0]
    assert F == pytest.approx(-k * g / 2, rel=1e-14)            # -k (q - r - g/2) outside


@pytest.mark.parametrize("dk", [600.0, -300.0])
def test_bilinear_spring_period(slider, dk):
    """k on the side q >= rest, k + dk below it: half a period of each, T = pi sqrt(m / k) +
    pi sqrt(m / (k + dk)); released at rest with speed v, q - r = (v / w1) sin(w1 t) for the
    first half, -(v / w2) sin(w2 (t - pi / w1)) for the second (a hardening and a softening
    side)."""
    m, k, r, v = 2.0, 800.0, 0.005, 0.3
    w1, w2 = np.sqrt(k / m), np.sqrt((k + dk) / m)
    t_half = np.pi / w1
    T = t_half + np.pi / w2
    t = np.linspace(0.0, T, 1001)
    want = np.where(t < t_half, v / w1 * np.sin(w1 * t), -v / w2 * np.sin(w2 * (t - t_half)))
    q, u = _run(slider, {"cart_tx": r, "cart_tx_rate": v}, t, {"dk": dk})
    np.testing.assert_allclose(q - r, want, rtol=0, atol=1e-9)
    assert u[-1] == pytest.approx(v, rel=1e-7)


def test_gap_and_bilinear_spring_store_their_energy(slider):
    """Spring, gap and bilinear spring are conservative: the generated spring energy (k/2
    deadzone^2 + dk/2 min(q - rest, 0)^2) plus the kinetic energy stays constant along a free
    motion that crosses every kink, and is that closed form at each sample."""
    k, r, g, dk, m = 800.0, 0.005, 0.02, 600.0, 2.0
    params = {"gw": g, "dk": dk}
    t = np.linspace(0.0, 1.0, 401)
    q, u = _run(slider, {"cart_tx": r, "cart_tx_rate": 0.4}, t, params)
    x = q - r
    dead = np.sign(x) * np.maximum(np.abs(x) - g / 2, 0.0)
    want = k / 2 * dead ** 2 + dk / 2 * np.minimum(x, 0.0) ** 2
    E = [slider.energy([qk], [uk], p=params) for qk, uk in zip(q, u, strict=True)]
    np.testing.assert_allclose([e["spring"] for e in E], want, rtol=1e-12, atol=1e-15)
    total = np.array([e["total"] for e in E])
    assert np.max(np.abs(total - m * 0.4 ** 2 / 2)) < 1e-9 * total[0]
    assert np.min(x) < -g / 2 and np.max(x) > g / 2     # both sides beyond the gap


def test_kinks_print_as_helpers_for_both_scalar_types():
    """Code compiled for double and double complex calls kg_kinks.h's helpers; the real-only
    printer keeps C's functions."""
    import sympy as sp

    from kanegen.codegen.printer import KanegenCPrinter
    x, g = sp.Symbol("x", real=True), sp.Symbol("g", real=True)
    both, real = KanegenCPrinter(["g"]), KanegenCPrinter(["g"], real=True)
    expr = sp.Min(sp.Max(x, -g / 2), g / 2) + sp.Abs(x) * x + sp.sign(x) + sp.Max(x, g, 1)
    text = both.doprint(expr)
    assert all(f in text for f in ("KG_MIN(", "KG_MAX(", "KG_ABS(", "KG_SIGN("))
    assert not any(f in text for f in ("fmin", "fmax", "fabs", "> 0"))
    assert all(f in real.doprint(expr) for f in ("fmin(", "fmax(", "fabs("))


def test_tree_matches_kanes_method(tree, tmp_path):
    """The generated kernels' forcing and mass matrix against SymPy's KanesMethod with the
    laws written independently (Piecewise deadzone in place of spring + gap, u^2 sign(u),
    a Piecewise bilinear spring), at states inside and outside the gaps, on both sides of the
    bilinear springs' rests."""
    path = tmp_path / "tree_laws.toml"
    path.write_text(TREE)
    M_ref, F_ref = lambdified(read_model(path))
    assert tree.kinds == ["velocity", "spring", "damper", "cubic_spring", "quadratic_damper",
                          "gap", "bilinear_spring"]
    rng = np.random.default_rng(5)
    p = tree.param_vector()
    rest = tree.rest_position(p)
    for _ in range(12):
        q = rest + rng.normal(scale=[2e-5, 0.05, 4e-5])
        u = rng.normal(scale=[0.5, 2.0, 2.0])
        F = tree.forcing(q, u, p=p)
        np.testing.assert_allclose(tree.mass_matrix(q, p), M_ref(q, p), rtol=1e-12,
                                   atol=1e-14)
        np.testing.assert_allclose(F, F_ref(q, u, 0.0, p), rtol=1e-12,
                                   atol=1e-12 * np.abs(F).max())


def test_small_motion_model_keeps_the_laws_in_full(tree, build_model):
    """Without large_motion the tree is linear in its kinematics but keeps the three laws
    whole (the linear part holds their slopes at the equilibrium: inside the base's gap no
    stiffness, the arm's bilinear spring the q >= rest side), so for small motion it follows
    the large-motion model; the linear part alone does not."""
    small = build_model(TREE_SMALL, "tree_laws_small")
    assert "large_motion" not in small.effects
    pv = small.param_vector()
    q0 = small.equilibrium(pv)
    np.testing.assert_allclose(q0, small.rest_position(pv), atol=1e-15)
    lin = small.linearize()
    # base: spring 400 cancelled inside its gap; arm: 30 (not 30 + 20/2); flap: inside its gap
    np.testing.assert_allclose(np.diag(lin.K), [0.0, 30.0, 0.0], atol=1e-9)
    law = small.joint_law_remainder(pv)
    assert list(law.active) == [0, 1, 2]
    np.testing.assert_allclose(law.kd, [400.0, 0.0, 10.0], rtol=1e-14)
    assert np.max(np.abs(law(q0, np.zeros(3)))) == 0.0
    t = np.linspace(0.0, 1.0, 1001)
    x0 = {"base_tx": 1e-5 + 3e-5, "arm_rz": -4e-5, "flap_rz": -2e-5 + 5e-5}
    q_small, _ = _run(small, x0, t)
    q_large, _ = _run(tree, x0, t)
    scale = np.max(np.abs(q_large - small.rest_position()), axis=0)
    err = np.max(np.abs(q_small - q_large), axis=0) / scale
    assert np.all(err < 5e-3), err
    # the linear part alone (the laws' remainder dropped) is another motion
    x = np.concatenate([small.checked({k: v for k, v in x0.items()}, 3, "q"), np.zeros(3)])
    from scipy.linalg import expm
    A, _ = lin.state_matrices()
    y = np.array([expm(A * tk) @ (x - np.concatenate([q0, np.zeros(3)])) for tk in t[::50]])
    lin_err = np.max(np.abs(y[:, :3] + q0 - q_large[::50]), axis=0) / scale
    assert np.all(lin_err > 0.1), lin_err


def test_small_motion_equilibrium_beyond_a_gap(build_model):
    """Gravity along the slider holds its small-motion equilibrium beyond the gap's edge, where
    the gap's force is constant nearby: the laws are still found (probed out to 10 times the
    coordinate's scale), and a motion that re-enters the gap follows the nonlinear kernels
    (exact for a slider)."""
    text = SLIDER.replace('name = "slider_laws"', 'name = "slider_laws_small"').replace(
        'effects = ["large_motion", ', 'gravity = [-9.81, 0, 0]\neffects = ["gravity", ')
    small = build_model(text, "slider_laws_small")
    m, k, r, g = 2.0, 800.0, 0.005, 0.02
    params = {"gw": g, "c2": 5.0, "dk": 300.0}
    q0 = small.equilibrium(params)
    # -k (x + g/2) - dk x = m 9.81, x = q0 - r: the bilinear spring acts from the rest on
    x = -(m * 9.81 + k * g / 2) / (k + 300.0)
    assert x < -g / 2 and q0[0] == pytest.approx(r + x, rel=1e-12)
    assert list(small.joint_law_remainder(params).active) == [0]
    t = np.linspace(0.0, 0.5, 501)
    x0 = {"cart_tx": q0[0] + 0.04}    # up through the gap and beyond its other edge
    q_small, _ = _run(small, x0, t, params)
    q_full, _ = _run(small, x0, t, params, linear=False)
    assert np.max(q_full) > r + g / 2
    assert np.max(np.abs(q_small - q_full)) < 3e-3 * np.max(np.abs(q_full - q0[0]))


def test_exact_jacobian_matches_central_differences(tree):
    """The complex-step Jacobian of the rhs through |u| u, the gaps' clip and the bilinear
    springs' min, against central differences of the real kernels away from the kinks."""
    rng = np.random.default_rng(2)
    p = tree.param_vector()
    rest = tree.rest_position(p)
    checked = 0
    while checked < 6:
        q = rest + rng.normal(scale=[2e-5, 0.05, 4e-5])
        u = rng.normal(scale=[0.5, 2.0, 2.0])
        x = q - rest
        near_kink = (np.min(np.abs(np.abs(x[[0, 2]]) - [1e-5, 2e-5])) < 2e-6
                     or np.min(np.abs(x[1:])) < 2e-6)
        if near_kink:
            continue
        state = np.concatenate([q, u])
        exact = tree.jacobian(0.0, state)
        approx = tree.jacobian(0.0, state, exact=False)
        np.testing.assert_allclose(exact, approx, rtol=1e-6, atol=1e-6 * np.abs(exact).max())
        checked += 1


def test_kink_slopes_are_the_side_of_increasing_q(slider):
    """At a kink the linearisation and the laws' remainder take the slope on the side of
    increasing q: a bilinear spring at its rest has k (the q >= rest side), just below k + dk;
    a gap's zero stiffness inside and at its lower edge, the spring's at its upper edge; the
    linear part plus the remainder is the full force. (Binary-exact values: the kinks are hit
    exactly.)"""
    k, r, g, dk = 800.0, 0.25, 0.5, 600.0
    for law, q0, want in (({"dk": dk}, r, k), ({"dk": dk}, r - 0.125, k + dk),
                          ({"gw": g}, r, 0.0), ({"gw": g}, r + g / 2, k),
                          ({"gw": g}, r - g / 2, 0.0)):
        params = {"r": r, **law}
        lin = slider.linearize(q0=[q0], p=params)
        assert lin.K[0, 0] == pytest.approx(want, abs=1e-9), (params, q0)
        remainder = slider.joint_law_remainder(params, q0=[q0])
        pv = slider.param_vector(params)
        F0 = slider.forcing([q0], [0.0], p=pv)[0]
        for x in (-0.75, -0.2, -0.0625, 0.1, 0.3, 0.8):
            F = slider.forcing([q0 + x], [0.0], p=pv)[0]
            F_split = F0 - lin.K[0, 0] * x + remainder([q0 + x], np.zeros(1))[0]
            assert F_split == pytest.approx(F, abs=1e-12 * k), (params, q0, x)


def test_negative_gap_is_refused(tmp_path, slider):
    """A gap is a width: a negative one, given or from a parameter's default, is an error
    naming the file, the body and the key; as a parameter value given to the compiled model,
    one naming the model and the key."""
    with pytest.raises(ModelError) as err:
        slider.param_vector({"gw": -0.01})
    message = str(err.value)
    assert "slider_laws" in message and "dof.cart_tx.gap" in message and "gw = -0.01" in message
    assert slider.param_vector({"gw": 0.01})[list(slider.parameters).index("gw")] == 0.01
    for gap, extra in (("-0.01", ""), ('"w"', "w = -0.002\n")):
        text = SLIDER.replace('gap = "gw"', f"gap = {gap}").replace(
            "[parameters]\n", "[parameters]\n" + extra)
        path = tmp_path / "negative_gap.toml"
        path.write_text(text)
        with pytest.raises(ModelError) as err:
            read_model(path)
        message = str(err.value)
        assert "negative_gap.toml" in message and "dof.cart_tx.gap" in message, message
        assert ">= 0" in message
