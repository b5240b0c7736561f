"""The LinearSystem of the linear analysis and of model reduction, against independent truths:
the FRF of the same ports (one complex solve of the second-order matrices per frequency) and
scipy's own frequency response, the roots of det(M s^2 + C s + K) and the damped modes, the
closed-form step and impulse responses of a 1-DOF oscillator, and the reduction of the same
TransferFunction. Models: the shared damped 5-mass chain and the shared oscillator rig at the
base-excited oscillator's values (conftest).
"""
import numpy as np
import pytest
from conftest import BAND, SDOF, TIP_IN, TIP_OUT
from scipy import signal

from kanegen.analysis import LinearSystem, frf, linear_system, modes
from kanegen.analysis.reduction import (
    ReducedModel,
    ReductionError,
    balanced_truncation,
    modal_truncation,
    reduce,
    reduce_cf,
    reduce_cf_search,
    transfer_function,
)
from kanegen.errors import InputError

# scipy's num/den of a 10-state system is badly conditioned (it says so); the CF model of
# order 4 matched at 1.8 and 4 Hz is unstable (it says so) - neither matters here
pytestmark = [pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients"),
              pytest.mark.filterwarnings("ignore:continued-fraction model:UserWarning")]

INPUTS = [TIP_IN, "ground_acceleration"]
OUTPUTS = [TIP_OUT, "m2_tx.velocity", "m3.acceleration.x", "m1_tx.acceleration"]
F = np.array([0.0, 0.7, 2.3, 5.1, 9.8])


@pytest.fixture(scope="module")
def sdof(oscillator):
    return oscillator


@pytest.fixture(scope="module")
def mimo(chain):
    return linear_system(chain, INPUTS, OUTPUTS)


def test_frequency_response_is_the_frf_and_scipys(chain, mimo):
    assert (mimo.n_states, mimo.n_inputs, mimo.n_outputs) == (10, 2, 4)
    assert mimo.inputs == INPUTS and mimo.outputs == OUTPUTS and len(mimo.states) == 10
    H = mimo.frequency_response(F)
    assert H.shape == (len(F), 4, 2)
    for i, out in enumerate(OUTPUTS):
        for j, inp in enumerate(INPUTS):
            truth = frf(chain, F, inp, out).response
            np.testing.assert_allclose(H[:, i, j], truth, rtol=1e-10,
                                       atol=1e-12 * np.abs(truth).max())
            # scipy goes through num/den of the 10-state system: polynomial accuracy only
            _, h = signal.freqresp(mimo.siso(i, j).to_scipy(), w=2 * np.pi * F)
            np.testing.assert_allclose(h, truth, rtol=1e-5, atol=1e-8 * np.abs(truth).max())
            assert mimo.units[i][j]
    # the transmissibility's direct term: absolute acceleration per ground acceleration
    assert mimo.D[2, 1] == pytest.approx(0.0, abs=1e-9) and np.abs(H[0, 2, 1] - 1) < 1e-9


def test_poles_are_the_damped_modes(chain, mimo):
    lin = chain.linearize()
    lam = mimo.poles()
    assert len(lam) == 10 and np.all(lam.real < 0)
    for s in lam:   # roots of det(M s^2 + C s + K): the dynamic stiffness is singular
        Z = lin.M * s * s + lin.C * s + lin.K
        sv = np.linalg.svd(Z, compute_uv=False)
        assert sv[-1] <= 1e-9 * sv[0]
    md = modes(lin)
    wn, zeta = 2 * np.pi * md.frequencies_hz, md.damping_ratios
    expect = np.concatenate([-zeta * wn + 1j * wn * np.sqrt(1 - zeta ** 2),
                             -zeta * wn - 1j * wn * np.sqrt(1 - zeta ** 2)])
    np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(expect), rtol=1e-9)


def test_step_and_impulse_of_the_oscillator_closed_form(sdof):
    m, k, c = 4.0, 6000.0, 30.0
    wn, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta ** 2)
    t = np.linspace(0, 1, 501)
    sys = linear_system(sdof, "drive", ["cart_tx", "cart_tx.velocity"], p=SDOF)
    step = sys.step(t)
    assert step.shape == (len(t), 2, 1)
    decay = np.exp(-zeta * wn * t)
    x = (1 - decay * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))) / k
    np.testing.assert_allclose(step[:, 0, 0], x, atol=1e-9 * np.abs(x).max())
    v = decay * np.sin(wd * t) / (m * wd)       # velocity of the step = displacement impulse
    np.testing.assert_allclose(step[:, 1, 0], v, atol=1e-9 * np.abs(v).max())
    imp = sys.impulse(t)
    np.testing.assert_allclose(imp[:, 0, 0], v, atol=1e-9 * np.abs(v).max())
    acc = linear_system(sdof, "drive", "cart_tx.acceleration", p=SDOF)
    assert acc.D[0, 0] == pytest.approx(1 / m)
    with pytest.raises(InputError, match="Dirac"):
        acc.impulse(t)


def test_reducing_a_system_is_reducing_its_transfer_function(chain):
    tf = transfer_function(chain, TIP_IN, TIP_OUT)
    sys = linear_system(chain, TIP_IN, TIP_OUT)
    assert sys.second_order["order"] == 0
    cases = [(reduce_cf, dict(match_hz=[1.8, 4.0])), (balanced_truncation, {}),
             (modal_truncation, {}), (reduce_cf_search, dict(max_fill=2))]
    for source in (sys, tf.system()):
        for method, options in cases:
            R_tf = method(tf, 4, **options)
            R_sys = method(source, 4, **options)
            np.testing.assert_allclose(R_sys.frequency_response(BAND),
                                       R_tf.frequency_response(BAND), rtol=1e-9)
            np.testing.assert_allclose(np.sort_complex(R_sys.poles()),
                                       np.sort_complex(R_tf.poles()), rtol=1e-9)
            assert R_sys.inputs == [TIP_IN] and R_sys.outputs == [TIP_OUT]
        for method in ("cf", "bt", "modal"):
            np.testing.assert_allclose(reduce(source, 6, method=method).frequency_response(BAND),
                                       reduce(tf, 6, method=method).frequency_response(BAND),
                                       rtol=1e-9)
    np.testing.assert_allclose(tf.system().frequency_response(BAND)[:, 0, 0],
                               tf.frequency_response(BAND), rtol=1e-9)


def test_reduced_model_is_a_linear_system(chain):
    full = linear_system(chain, TIP_IN, TIP_OUT)
    for method in ("cf", "bt", "modal"):
        R = reduce(full, 8, method=method)
        assert isinstance(R, ReducedModel) and isinstance(R, LinearSystem)
        assert R.n_states == R.order == 8 and R.A.shape == (8, 8)
        assert (R.n_inputs, R.n_outputs) == (1, 1) and R.units[0][0] == full.units[0][0]
        H = LinearSystem.frequency_response(R, BAND)
        assert H.shape == (len(BAND), 1, 1)
        np.testing.assert_allclose(H[:, 0, 0], R.frequency_response(BAND), rtol=1e-8)
        _, h = signal.freqresp(R.to_scipy(), w=2 * np.pi * BAND)
        np.testing.assert_allclose(h, R.frequency_response(BAND), rtol=1e-7)
        # step of R against scipy's step of R's own num/den, and near the full model's
        t = np.linspace(0, 4, 400)
        num, den = R.tf()
        _, y = signal.step((num, den), T=t)
        step = R.step(t)[:, 0, 0]
        np.testing.assert_allclose(step, y, atol=1e-7 * np.abs(y).max())
        ref = full.step(t)[:, 0, 0]
        assert np.abs(step - ref).max() < 0.05 * np.abs(ref).max()
        one = R.siso(TIP_OUT, TIP_IN)
        np.testing.assert_allclose(one.poles(), R.poles())


def test_errors(chain, mimo):
    A = -np.eye(2)
    with pytest.raises(InputError, match="B has shape"):
        LinearSystem(A, np.ones((3, 1)), np.ones((1, 2)))
    with pytest.raises(InputError, match="C has shape"):
        LinearSystem(A, np.ones((2, 1)), np.ones((1, 3)))
    with pytest.raises(InputError, match="D has shape"):
        LinearSystem(A, np.ones((2, 1)), np.ones((1, 2)), np.ones((2, 2)))
    with pytest.raises(InputError, match="A must be a square"):
        LinearSystem(np.ones((2, 3)), np.ones((2, 1)), np.ones((1, 2)))
    with pytest.raises(InputError, match="1 input names for 2 inputs"):
        LinearSystem(A, np.ones((2, 2)), np.ones((1, 2)), inputs=["a"])
    with pytest.raises(InputError, match="no output 'nope'"):
        mimo.siso("nope")
    with pytest.raises(ReductionError, match="reduction is SISO"):
        reduce(mimo, 4, method="bt")
    bare = LinearSystem(mimo.A, mimo.B[:, :1], mimo.C[:1])
    with pytest.raises(ReductionError, match="no second-order form"):
        balanced_truncation(bare, 4)
    # a channel of a MIMO system carries no second-order form; its own builder does
    with pytest.raises(ReductionError, match="no second-order form"):
        reduce(mimo.siso(0, 0), 4)
    with pytest.raises(InputError, match="unknown input"):
        linear_system(chain, ["nope"], [TIP_OUT])
