"""Finite-segment beams (seed 000, first note): convergence to Euler-Bernoulli, rigid-body
modes, end conditions, the scaling law (Eq. 14-16) and updating to noisy test data.

Truth is independent of kanegen: beta_n L from the closed-form frequency equations
(cosh x cos x = +-1, tan x = tanh x) by brentq. Compiled models are few and small: plane
free-free N = 5, 10, 20 (one model file each, also used for damping and the tip-force FRF),
clamped-free N = 5 and a 3D free-free N = 3.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from kanegen.analysis.updating import update_parameters
from kanegen.linear import LinearModel
from kanegen.model import to_toml
from kanegen.models.beams import (
    beam_frequencies,
    beam_linearize,
    circular_section,
    finite_segment_beam,
    point_jacobians,
    scale_beam_stiffness,
    similar_beam_parameters,
    similarity_frequency_factor,
)

# the seed's rod, read so that it reproduces Table 3's analytical column (reference README)
L_ROD, EI_ROD = 0.889, 6.89e10 * math.pi * 0.0127 ** 4 / 64
MU_ROD = EI_ROD / 231.72


def roots(f, count, lo=0.5):
    """First ``count`` positive roots of f (not poles): scan and bisect."""
    out, x, h = [], lo, 0.01
    while len(out) < count:
        if f(x) * f(x + h) < 0:
            r = brentq(f, x, x + h, xtol=1e-14)
            if abs(f(r)) < min(abs(f(x)), abs(f(x + h))):   # a root, not a pole of tan
                out.append(r)
        x += h
    return np.array(out)


BL_FREE_FREE = roots(lambda x: np.cosh(x) * np.cos(x) - 1.0, 5, lo=1.0)
BL_CANTILEVER = roots(lambda x: np.cosh(x) * np.cos(x) + 1.0, 5)
BL_FREE_PINNED = roots(lambda x: np.tan(x) - np.tanh(x), 4, lo=1.0)


def eb_hz(bl, EI=EI_ROD, mu=MU_ROD, L=L_ROD):
    return bl ** 2 / (2 * np.pi * L ** 2) * np.sqrt(EI / mu)


def rod(n, ends="free-free", **kw):
    kw.setdefault("damping", 0.0)
    kw.setdefault("forces", ["tip"])
    return finite_segment_beam(n, L_ROD, MU_ROD, EI_ROD, ends=ends, **kw)


@pytest.fixture(scope="module")
def beam(build_model):
    """Compiled rod models by (n, ends), built once per test session."""
    def _get(n, ends="free-free", **kw):
        m = rod(n, ends, **kw)
        return build_model(to_toml(m.to_dict()), m.to_dict()["name"])
    return _get


def bending(model, **kw):
    return beam_frequencies(beam_linearize(model, **kw))["bending_xz"]


def test_closed_form_truth():
    np.testing.assert_allclose(BL_FREE_FREE, [4.730041, 7.853205, 10.995608, 14.137165,
                                              17.278760], atol=1e-6)
    np.testing.assert_allclose(BL_CANTILEVER[:3], [1.875104, 4.694091, 7.854757], atol=1e-6)


def test_model_description_has_units_and_parameter_expressions():
    m = rod(5, EA=1e7, radius_of_gyration=0.003)
    d = m.to_dict()
    assert all(v["unit"] for v in d["parameters"].values())
    assert set(d["parameters"]) == {"L", "mu", "EI", "EA", "r_g", "eta"}
    assert d["body"][1]["location"] == ["L/5", 0, 0]
    assert d["body"][1]["dof"]["seg2_ry"]["stiffness"] == "EI*5/L"
    desc = m.describe()
    assert desc.coordinates[:3] == ["seg1_tx", "seg1_tz", "seg1_ry"]
    assert len(desc.coordinates) == 3 + 2 * 4


def test_rigid_body_modes_free_free(beam):
    lin = beam_linearize(beam(20))
    fam = beam_frequencies(lin)
    assert len(fam["rigid"]) == 3
    assert fam["rigid_by_family"] == {"axial": 1, "bending_xz": 2, "bending_xy": 0,
                                      "torsion": 0}
    assert max(fam["rigid"]) < 1e-6 * fam["bending_xz"][0]
    # transverse translation and rigid rotation about the root carry no spring force
    i_tz, i_ry = lin.coordinates.index("seg1_tz"), lin.coordinates.index("seg1_ry")
    rot = np.zeros(lin.n)
    rot[i_ry] = 1.0
    trans = np.zeros(lin.n)
    trans[i_tz] = 1.0
    assert np.abs(lin.K @ rot).max() < 1e-9 * np.abs(lin.K).max()
    assert np.abs(lin.K @ trans).max() < 1e-9 * np.abs(lin.K).max()


@pytest.mark.slow   # a convergence study
def test_free_free_converges_to_euler_bernoulli_monotonically(beam):
    errs = {}
    for n in (5, 10, 20):
        f = bending(beam(n))
        assert len(f) == n - 1                       # N - 1 bending modes in the plane
        errs[n] = f[:5] / eb_hz(BL_FREE_FREE[:len(f[:5])]) - 1
    assert np.all(np.abs(errs[20]) < 1e-3)          # 0.05 % at N = 20 for modes 1-5
    assert np.all(np.abs(errs[10]) < 2e-2)
    for a, b in ((5, 10), (10, 20)):                # monotone, from below
        k = len(errs[a])
        assert np.all(errs[a] < 0) and np.all(errs[b] < 0)
        assert np.all(np.abs(errs[b][:k]) < np.abs(errs[a][:k]))
    p = -np.log(np.abs(errs[20] / errs[10])) / np.log(2.0)
    assert np.all((p > 3.8) & (p < 5.2)), p         # error ~ N^-4


@pytest.mark.slow   # a convergence study
def test_cantilever_root_clamp_equals_tip_clamp_and_converges(beam):
    # clamped root (compiled) and clamped tip (linear constraint + 2EI/l spring) mirror each other
    f_root = bending(beam(5, "clamped-free"))
    f_tip = bending(beam(5), tip="clamped")
    np.testing.assert_allclose(f_root, f_tip, rtol=1e-10)
    assert len(f_root) == 5
    e5 = f_tip[:3] / eb_hz(BL_CANTILEVER[:3]) - 1
    f20 = bending(beam(20), tip="clamped")
    e20 = f20[:3] / eb_hz(BL_CANTILEVER[:3]) - 1
    assert np.all(np.abs(e20) < 1e-2)               # beta L -> 1.8751, 4.6941, 7.8548
    bl20 = np.sqrt(2 * np.pi * f20[:3] * L_ROD ** 2 / np.sqrt(EI_ROD / MU_ROD))
    np.testing.assert_allclose(bl20, [1.8751, 4.6941, 7.8548], rtol=4e-3)
    p = -np.log(np.abs(e20 / e5)) / np.log(4.0)
    assert np.all((p > 1.8) & (p < 2.3)), p         # error ~ N^-2 with clamped ends


def test_tip_pin_gives_free_pinned(beam):
    fam = beam_frequencies(beam_linearize(beam(20), tip="pinned"))
    assert len(fam["rigid"]) == 1                    # rotation about the pin
    np.testing.assert_allclose(fam["bending_xz"][:4], eb_hz(BL_FREE_PINNED), rtol=1e-3)


@pytest.mark.slow   # a convergence study
def test_3d_beam_families(build_model):
    sec = circular_section(0.0127, 6.89e10, 2700.0)
    m = finite_segment_beam(3, L_ROD, plane=False, name="rod3d", **sec)
    model = build_model(to_toml(m.to_dict()), "rod3d")
    fam = beam_frequencies(beam_linearize(model))
    assert len(fam["rigid"]) == 6
    assert fam["rigid_by_family"] == {"axial": 1, "bending_xz": 2, "bending_xy": 2,
                                      "torsion": 1}
    for name in ("bending_xz", "bending_xy", "torsion", "axial"):
        assert len(fam[name]) == 2, name
    np.testing.assert_allclose(fam["bending_xz"], fam["bending_xy"], rtol=1e-9)  # round section
    # torsion and extension chains: rigid segments with GJ/l, EA/l springs, closed form
    # w_j = 2 sqrt(k/J) sin(j pi / 2N) for a free-free chain of N equal inertias
    seg_len = L_ROD / 3
    polar = sec["mass_per_length"] * seg_len * 2 * sec["radius_of_gyration"] ** 2
    for name, k, inertia in (("torsion", sec["GJ"] / seg_len, polar),
                             ("axial", sec["EA"] / seg_len, sec["mass_per_length"] * seg_len)):
        w = 2 * np.sqrt(k / inertia) * np.sin(np.arange(1, 3) * np.pi / 6)
        np.testing.assert_allclose(2 * np.pi * fam[name], w, rtol=1e-9)
    # a pinned tip: transverse translations held, axial restraint by the half-segment 2 EA/l
    pinned = beam_frequencies(beam_linearize(model, tip="pinned"))
    assert pinned["rigid_by_family"] == {"axial": 0, "bending_xz": 1, "bending_xy": 1,
                                         "torsion": 1}
    k, mass = sec["EA"] / seg_len, sec["mass_per_length"] * seg_len
    K = k * np.array([[1.0, -1, 0], [-1, 2, -1], [0, -1, 1 + 2]])
    w = np.sqrt(np.linalg.eigvalsh(K) / mass)
    np.testing.assert_allclose(2 * np.pi * pinned["axial"], w, rtol=1e-9)
    np.testing.assert_allclose(pinned["bending_xz"], pinned["bending_xy"], rtol=1e-9)


def test_scaling_law(beam):
    model = beam(5)
    C_l, C_r = 10.0, 4.0
    q0 = np.zeros(model.n)
    small = model.linearize(q0=q0)
    # built directly at the larger size: the similar rod's own section, same material
    density = MU_ROD / (math.pi * 0.0127 ** 2 / 4)
    big = circular_section(C_r * 0.0127, 6.89e10, density)
    large = model.linearize(q0=q0, p={"L": C_l * L_ROD, "mu": big["mass_per_length"],
                                      "EI": big["EI"]})
    # Eq. 16: the joint bending spring EI/l scales by xi = C_r^4 / C_l^n with n = 1
    j = model.coordinates.index("seg3_ry")
    xi = scale_beam_stiffness(1.0, C_l, C_r, n=1)
    assert large.K[j, j] / small.K[j, j] == pytest.approx(xi, rel=1e-12)
    assert xi == pytest.approx(C_r ** 4 / C_l)
    # predicted: springs x xi, masses x C_r^2 C_l, inertias x C_r^2 C_l^3
    angle = np.array([c.endswith(("_rx", "_ry", "_rz")) for c in model.coordinates])
    D = np.where(angle, 1.0, 1.0 / C_l)
    pred = LinearModel(C_r ** 2 * C_l ** 3 * D[:, None] * small.M * D[None, :], small.C,
                       xi * D[:, None] * small.K * D[None, :], small.B, q0,
                       list(model.coordinates), [])
    f_pred = beam_frequencies(pred)["bending_xz"]
    f_large = beam_frequencies(large)["bending_xz"]
    f_small = beam_frequencies(small)["bending_xz"]
    np.testing.assert_allclose(f_pred, f_large, rtol=1e-10)
    np.testing.assert_allclose(f_large / f_small, similarity_frequency_factor(C_l, C_r),
                               rtol=1e-10)
    sim = similar_beam_parameters(model.parameters, C_l, C_r)
    np.testing.assert_allclose(beam_frequencies(model.linearize(q0=q0, p=sim))["bending_xz"],
                               f_large, rtol=1e-10)


def test_update_stiffness_to_noisy_frequencies(beam):
    model = beam(5)
    q0 = np.zeros(model.n)
    rng = np.random.default_rng(20240613)
    true = model.linearize(q0=q0)
    f_meas = beam_frequencies(true)["bending_xz"] * (1 + 1e-3 * rng.standard_normal(4))
    res = update_parameters(model, f_meas, parameters=["EI"], p={"EI": 1.4 * EI_ROD}, q0=q0)
    assert res.success
    assert res.initial["EI"] == pytest.approx(1.4 * EI_ROD)
    assert res.parameters["EI"] == pytest.approx(EI_ROD, rel=2e-3)
    assert res.relative_std["EI"] < 2e-3
    np.testing.assert_allclose(res.frequencies_hz, f_meas, rtol=3e-3)


def test_update_stiffness_damping_mass_to_noisy_frf(beam):
    model = beam(5)
    q0 = np.zeros(model.n)
    eta_true = 2e-5      # s: damping ratios 0.4 % (mode 1) to 3 % (mode 4)
    truth = {"EI": EI_ROD, "mu": MU_ROD, "eta": eta_true}
    lin = model.linearize(q0=q0, p=truth)
    tip = point_jacobians(model, "seg5", [L_ROD / 5, 0, 0], q0)[0][2]   # tip z per u
    freqs = np.linspace(20.0, 600.0, 300)
    H = lin.receptance(freqs, 0) @ tip
    rng = np.random.default_rng(7)
    H_meas = H * (1 + 0.02 * (rng.standard_normal(freqs.size)
                              + 1j * rng.standard_normal(freqs.size)) / np.sqrt(2))
    start = {"EI": 1.25 * EI_ROD, "mu": 0.85 * MU_ROD, "eta": 3 * eta_true}
    res = update_parameters(model, parameters=["EI", "mu", "eta"], p=start, q0=q0,
                            frf=(freqs, H_meas, "F_seg5_z", tip),
                            bounds={"eta": (1e-8, 1e-2)})
    assert res.success
    assert res.parameters["EI"] == pytest.approx(EI_ROD, rel=5e-3)
    assert res.parameters["mu"] == pytest.approx(MU_ROD, rel=5e-3)
    assert res.parameters["eta"] == pytest.approx(eta_true, rel=0.1)
    for k in ("EI", "mu", "eta"):   # the reported uncertainty covers the actual error
        assert abs(res.parameters[k] / truth[k] - 1) < 4 * res.relative_std[k] + 1e-4, k
