"""The seated human (seed 002): the vertical trunk chain against the reference's derived
numbers, and the 78-DOF tree's transmissibility as a regression."""
import numpy as np
import pytest

from kanegen.analysis import frf, modes
from kanegen.models.human import variant_text


@pytest.fixture(scope="module")
def trunk_chain(build_model):
    return build_model(variant_text("trunk_chain"), "human13_trunk_chain")


def test_trunk_chain_matches_reference(trunk_chain):
    """../shared/reference: 5-DOF serial vertical chain with Table 3 masses and Table 5 k, c:
    undamped 4.798, 15.263, 21.253, 46.655, 85.739 Hz; head/seat peak 2.25 at 4.55 Hz."""
    lin = trunk_chain.linearize()
    f_u, _ = lin.undamped_modes()
    np.testing.assert_allclose(f_u, [4.798, 15.263, 21.253, 46.655, 85.739], rtol=2e-4)
    f = np.linspace(0.5, 20, 3901)
    H = frf(trunk_chain, f, "ground_acceleration", "head.acceleration.z", lin=lin)
    (fp, peak), = H.peaks(1)
    assert fp == pytest.approx(4.55, abs=0.01) and peak == pytest.approx(2.25, abs=0.01)
    # within the window for the seed's 4.85 Hz, 'slightly over 2' peak
    assert abs(fp / 4.85 - 1) < 0.10 and 1.5 < peak < 2.5


def test_full_tree_regression():
    """The 78-DOF tree with the bundled (documented, partly assumed) values. Regression only:
    its main vertical peak sits at 3.6 Hz, below the seed's 4.85 Hz, because the legs and arms
    (37 kg) load the seat spring too (see the README's study)."""
    import kanegen
    model = kanegen.load("human13")
    lin = model.linearize()
    f = np.linspace(0.5, 20, 800)
    H = frf(model, f, "ground_acceleration", "head@0.006,0,0.028.acceleration.z", lin=lin)
    peaks = dict(H.peaks(2))
    main = max(fp for fp in peaks if fp > 3)
    assert main == pytest.approx(3.58, abs=0.05)
    md = modes(lin)
    assert md.frequencies_hz[0] == pytest.approx(0.97, abs=0.01)    # trunk pitch on the seat


def test_full_tree_with_supported_limbs_meets_the_seed_window(build_model):
    """78 DOF, thighs on the seat and arms on armrests (the Table 5 seat spring carries the
    trunk alone): main peak within 10 % of 4.85 Hz and between 1.5 and 2.5."""
    model = build_model(variant_text("limbs_supported"), "human13_limbs_supported")
    assert model.n == 78
    f = np.linspace(0.5, 20, 800)
    H = frf(model, f, "ground_acceleration", "head@0.006,0,0.028.acceleration.z")
    fp, peak = max(H.peaks(3), key=lambda x: x[1])
    assert abs(fp / 4.85 - 1) < 0.10 and 1.5 < peak < 2.5
    assert fp == pytest.approx(4.55, abs=0.05) and peak == pytest.approx(2.16, abs=0.05)


def test_c_integrator_with_measured_seat_acceleration(trunk_chain):
    """The trunk chain moves by vertical translations only, so its nonlinear equations are
    linear: the C integrator (Dormand-Prince, stepping from sample to sample of a measured,
    linearly interpolated seat acceleration) must reproduce the exact first-order-hold solution
    of the linearised model (matrix exponential), and LSODA."""
    from kanegen.validation import SampledInputs, integrate
    m = trunk_chain
    pv = m.param_vector()
    t = np.arange(0, 2.0, 1 / 500)
    rng = np.random.default_rng(3)
    seat = 3.0 * np.sin(2 * np.pi * 4.0 * t) + 2.0 * rng.standard_normal(len(t))   # m/s^2
    w = SampledInputs(t, {"ground_acceleration": seat})
    x0 = np.concatenate([m.equilibrium(pv), np.zeros(m.n)])
    x0[m.n] = 0.05   # lower torso moving up at 5 cm/s
    exact = integrate(m, t, x0, pv, w, linear=True)
    dopri = integrate(m, t, x0, pv, w, linear=False)
    lsoda = integrate(m, t, x0, pv, w, linear=False, method="lsoda")
    assert exact.info["method"] == "exact" and dopri.info["method"] == "dopri"
    scale = np.max(np.abs(exact.q - exact.q[0]))
    assert np.max(np.abs(dopri.q - exact.q)) < 1e-6 * scale
    assert np.max(np.abs(lsoda.q - exact.q)) < 1e-5 * scale
    # the impulse load (zero amplitude here) is left to the model's law: a law input that
    # vanishes does not stop the exact solution, and one that acts is integrated with its edges
    pulse = integrate(m, t, x0, m.param_vector({"impulse_force": 15.0}), w, linear=True)
    assert pulse.info["method"] == "lsoda" and pulse.info["restarts"] == 2
    pulse_c = integrate(m, t, x0, m.param_vector({"impulse_force": 15.0}), w, linear=False)
    assert pulse_c.info["method"] == "dopri"
    assert np.max(np.abs(pulse_c.q - pulse.q)) < 1e-5 * np.max(np.abs(pulse.q - pulse.q[0]))
