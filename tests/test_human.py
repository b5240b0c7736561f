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
    (37 kg) load the seat spring too (see docs/studies.md)."""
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


@pytest.mark.slow   # the 78-DOF study of seed 002's vertical peak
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
    from kanegen.inputs import SampledInputs
    from kanegen.simulation import integrate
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


def test_small_motion_model_keeps_its_joint_laws(build_model):
    """A model without large_motion keeps its friction and cubic springs in full: the
    exponential integrator (linear part exact, the laws' remainder held first-order) must give
    what the nonlinear kernels give -- for the trunk chain, whose kinematics are linear, the
    two formulations describe the same system."""
    from kanegen.inputs import SampledInputs
    from kanegen.simulation import integrate
    text = variant_text("trunk_chain").replace('name = "human13_trunk_chain"',
                                               'name = "trunk_laws"\neffects = ["gravity", '
                                               '"viscous_damping", "coulomb_friction", '
                                               '"cubic_stiffness"]')
    text = text.replace('damping = "c_lumbar_z" }', 'damping = "c_lumbar_z", '
                        'cubic_stiffness = 2.0e9 }').replace(
        'damping = "c_neck_upper_z" }', 'damping = "c_neck_upper_z", friction = 20.0, '
        'friction_velocity = 0.02 }')
    m = build_model(text, "trunk_laws")
    assert "large_motion" not in m.effects
    pv = m.param_vector()
    law = m.joint_law_remainder(pv)
    assert [m.coordinates[i] for i in law.active] == ["center_torso_tz", "head_tz"]
    q0 = m.equilibrium(pv)
    assert np.max(np.abs(law(q0, np.zeros(m.n)))) < 1e-9     # no remainder at the equilibrium
    t = np.arange(0, 3, 1 / 200)
    seat = 6.0 * np.sin(2 * np.pi * (2 + 1.5 * t) * t)
    w = SampledInputs(t, {"ground_acceleration": seat})
    x0 = np.concatenate([q0, np.zeros(m.n)])
    small = integrate(m, t, x0, pv, w, linear=True)
    full = integrate(m, t, x0, pv, w, linear=False)
    plain = integrate(m, t, x0, pv, w, linear=True, method="lsoda")
    assert small.info["method"] == "exponential" and full.info["method"] == "dopri"
    motion = np.max(np.abs(full.q - q0))
    assert np.max(np.abs(small.q - full.q)) < 2e-3 * motion
    assert np.max(np.abs(plain.q - full.q)) < 1e-5 * motion      # LSODA, same equations
    # an accelerometer sees the laws too: the small-motion model's acceleration output
    # against the nonlinear kernels'
    from kanegen.measure import Measurement
    from kanegen.measure.channels import channels_from
    head = Measurement("time", t, {"head_acc": t}, {}, "")
    m.outputs["head_acc"] = {"body": "head", "point": [0.0, 0.0, 0.0],
                             "quantity": "acceleration", "axis": "z"}
    a_small = channels_from(m, head, pv, w, True, x0)[0]["head_acc"]
    a_full = channels_from(m, head, pv, w, False, x0)[0]["head_acc"]
    assert np.max(np.abs(a_small - a_full)) < 1e-2 * np.max(np.abs(a_full))
    # and the laws matter here: the plain linearisation (laws dropped) is far off
    import dataclasses

    from kanegen.integrators import exact_linear_response
    from kanegen.simulation import linear_workspace
    plain = dataclasses.replace(linear_workspace(m, pv), law=None, exponentials={})
    dropped = exact_linear_response(m, t, x0, plain, w.on_grid(m, t)[0])[:, :m.n]
    assert np.max(np.abs(dropped - full.q)) > 20 * np.max(np.abs(small.q - full.q))
