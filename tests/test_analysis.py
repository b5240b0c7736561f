"""Modal and frequency analysis against closed forms and against simulation."""
import numpy as np
import pytest
from conftest import SDOF

import kanegen
from kanegen.analysis import frf, modes, spectrum, spectrum_peaks

# the base-excited single DOF: the shared oscillator rig at the values SDOF (4 kg, 6000 N/m,
# 30 N s/m, a 10 N sweep 1 -> 30 Hz over 8 s on 'drive'); closed-form transmissibility and
# damping ratio


@pytest.fixture(scope="module")
def sdof(oscillator):
    return oscillator


def test_uniform_chain_frequencies_closed_form(chain):
    md = modes(chain.linearize(p={"c": 0.0}))   # the shared chain, undamped
    n, k, m = 5, 900.0, 1.5
    j = np.arange(1, n + 1)
    w = 2 * np.sqrt(k / m) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1)))
    np.testing.assert_allclose(md.frequencies_hz, w / (2 * np.pi), rtol=1e-12)
    assert md.proportional and np.all(md.damping_ratios == 0)


def test_sdof_damping_ratio_and_transmissibility(sdof):
    m, k, c = 4.0, 6000.0, 30.0
    md = modes(sdof.linearize(p=SDOF))
    wn = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    assert md.frequencies_hz[0] == pytest.approx(wn / (2 * np.pi), rel=1e-12)
    assert md.damping_ratios[0] == pytest.approx(zeta, rel=1e-12)
    f = np.linspace(0.5, 30, 200)
    H = frf(sdof, f, "ground_acceleration", "cart.acceleration.x", p=SDOF)
    r = 2 * np.pi * f / wn
    T = np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r ** 2) ** 2 + (2 * zeta * r) ** 2))
    np.testing.assert_allclose(H.magnitude, T, rtol=1e-10)
    # receptance of a force input: 1 / (k - w^2 m + i w c)
    w = 2 * np.pi * f
    R = frf(sdof, f, "drive", "cart_tx", p=SDOF)
    np.testing.assert_allclose(R.response, 1 / (k - w ** 2 * m + 1j * w * c), rtol=1e-10)
    A = frf(sdof, f, "force:cart@0,0,0:x", "cart.acceleration.x", p=SDOF)
    np.testing.assert_allclose(A.response, -w ** 2 / (k - w ** 2 * m + 1j * w * c), rtol=1e-10)


def test_frf_equals_fft_of_simulated_response(sdof):
    """The sweep-driven nonlinear simulation, Fourier transformed, gives the same FRF."""
    t = np.arange(0, 12.0, 1 / 400)
    res = kanegen.simulate(sdof, (0, t[-1]), x0=np.zeros(2), t_eval=t, params=SDOF, rtol=1e-10,
                           atol=1e-13)
    p = sdof.param_vector(SDOF)
    force = np.array([sdof.input_vector(tk, p)[0] for tk in t])
    X, F = np.fft.rfft(res["cart_tx"]), np.fft.rfft(force)
    f = np.fft.rfftfreq(len(t), t[1] - t[0])
    band = (f > 3) & (f < 25)          # well inside the swept band
    H = frf(sdof, f[band], "drive", "cart_tx", p=SDOF)
    np.testing.assert_allclose(X[band] / F[band], H.response, rtol=2e-2)


def test_spectrum_of_a_sine():
    t = np.arange(0, 4, 1 / 200)
    f, a = spectrum(t, 0.7 * np.sin(2 * np.pi * 5 * t))
    (fp, ap), = spectrum_peaks(f, a, count=1)
    assert fp == pytest.approx(5.0) and ap == pytest.approx(0.7, rel=1e-6)


def test_bad_frf_channels(sdof):
    from kanegen.errors import InputError
    with pytest.raises(InputError, match="unknown input 'drve'.*did you mean 'drive'"):
        frf(sdof, [1.0], "drve", "cart_tx")
    with pytest.raises(InputError, match="unknown body 'crt'"):
        frf(sdof, [1.0], "drive", "crt.acceleration.x")


def test_step_and_impulse_responses_closed_form(sdof):
    from kanegen.analysis import time_response
    m, k, c = 4.0, 6000.0, 30.0
    wn, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta ** 2)
    t = np.linspace(0, 1, 501)
    step = time_response(sdof, t, "drive", "cart_tx", kind="step", p=SDOF)
    exact = (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))) / k
    np.testing.assert_allclose(step, exact, atol=1e-9 * np.abs(exact).max())
    imp = time_response(sdof, t, "drive", "cart_tx", kind="impulse", p=SDOF)
    np.testing.assert_allclose(imp, np.exp(-zeta * wn * t) * np.sin(wd * t) / (m * wd),
                               atol=1e-9 / (m * wd))
