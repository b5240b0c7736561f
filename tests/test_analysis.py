"""Modal and frequency analysis against closed forms and against simulation."""
import numpy as np
import pytest

import kanegen
from kanegen.analysis import frf, modes, spectrum, spectrum_peaks

# base-excited single DOF: closed-form transmissibility and damping ratio
SDOF = """
name = "sdof"
[parameters]
m = { value = 4.0, unit = "kg" }
k = { value = 6000.0, unit = "N/m" }
c = { value = 30.0, unit = "N s/m" }
[[body]]
name = "mass"
parent = "ground"
joint = "prismatic"
axis = "z"
mass = "m"
[body.dof]
mass_tz = { stiffness = "k", damping = "c" }
[[load]]
name = "shaker"
body = "mass"
direction = "z"
law = { type = "sweep", amplitude = 10.0, f_start = 1.0, f_end = 30.0, duration = 8.0 }
[ground_motion]
direction = "z"
acceleration = { type = "harmonic", amplitude = 0.0, frequency = 1.0 }
"""

CHAIN = """
name = "spring_chain"
description = "five equal masses in a fixed-free chain of equal springs"
[parameters]
m = { value = 1.5, unit = "kg" }
k = { value = 900.0, unit = "N/m" }
""" + "".join(f"""
[[body]]
name = "m{i}"
parent = "{'ground' if i == 1 else f'm{i - 1}'}"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
m{i}_tx = {{ stiffness = "k" }}
""" for i in range(1, 6))


@pytest.fixture(scope="module")
def sdof(build_model):
    return build_model(SDOF, "sdof")


def test_uniform_chain_frequencies_closed_form(build_model):
    model = build_model(CHAIN, "spring_chain")
    md = modes(model.linearize())
    n, k, m = 5, 900.0, 1.5
    j = np.arange(1, n + 1)
    w = 2 * np.sqrt(k / m) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1)))
    np.testing.assert_allclose(md.frequencies_hz, w / (2 * np.pi), rtol=1e-12)
    assert md.proportional and np.all(md.damping_ratios == 0)


def test_sdof_damping_ratio_and_transmissibility(sdof):
    m, k, c = 4.0, 6000.0, 30.0
    md = modes(sdof.linearize())
    wn = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    assert md.frequencies_hz[0] == pytest.approx(wn / (2 * np.pi), rel=1e-12)
    assert md.damping_ratios[0] == pytest.approx(zeta, rel=1e-12)
    f = np.linspace(0.5, 30, 200)
    H = frf(sdof, f, "ground_acceleration", "mass.acceleration.z")
    r = 2 * np.pi * f / wn
    T = np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r ** 2) ** 2 + (2 * zeta * r) ** 2))
    np.testing.assert_allclose(H.magnitude, T, rtol=1e-10)
    # receptance of a force input: 1 / (k - w^2 m + i w c)
    w = 2 * np.pi * f
    R = frf(sdof, f, "shaker", "mass_tz")
    np.testing.assert_allclose(R.response, 1 / (k - w ** 2 * m + 1j * w * c), rtol=1e-10)
    A = frf(sdof, f, "force:mass@0,0,0:z", "mass.acceleration.z")
    np.testing.assert_allclose(A.response, -w ** 2 / (k - w ** 2 * m + 1j * w * c), rtol=1e-10)


def test_frf_equals_fft_of_simulated_response(sdof):
    """The sweep-driven nonlinear simulation, Fourier transformed, gives the same FRF."""
    t = np.arange(0, 12.0, 1 / 400)
    res = kanegen.simulate(sdof, (0, t[-1]), x0=np.zeros(2), t_eval=t, rtol=1e-10, atol=1e-13)
    p = sdof.param_vector()
    force = np.array([sdof.input_vector(tk, p)[0] for tk in t])
    X, F = np.fft.rfft(res["mass_tz"]), np.fft.rfft(force)
    f = np.fft.rfftfreq(len(t), t[1] - t[0])
    band = (f > 3) & (f < 25)          # well inside the swept band
    H = frf(sdof, f[band], "shaker", "mass_tz")
    np.testing.assert_allclose(X[band] / F[band], H.response, rtol=2e-2)


def test_spectrum_of_a_sine():
    t = np.arange(0, 4, 1 / 200)
    f, a = spectrum(t, 0.7 * np.sin(2 * np.pi * 5 * t))
    (fp, ap), = spectrum_peaks(f, a, count=1)
    assert fp == pytest.approx(5.0) and ap == pytest.approx(0.7, rel=1e-6)


def test_bad_frf_channels(sdof):
    from kanegen.errors import InputError
    with pytest.raises(InputError, match="unknown input 'shakr'.*did you mean 'shaker'"):
        frf(sdof, [1.0], "shakr", "mass_tz")
    with pytest.raises(InputError, match="unknown body 'mas'"):
        frf(sdof, [1.0], "shaker", "mas.acceleration.z")


def test_step_and_impulse_responses_closed_form(sdof):
    from kanegen.analysis import time_response
    m, k, c = 4.0, 6000.0, 30.0
    wn, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta ** 2)
    t = np.linspace(0, 1, 501)
    step = time_response(sdof, t, "shaker", "mass_tz", kind="step")
    exact = (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))) / k
    np.testing.assert_allclose(step, exact, atol=1e-9 * np.abs(exact).max())
    imp = time_response(sdof, t, "shaker", "mass_tz", kind="impulse")
    np.testing.assert_allclose(imp, np.exp(-zeta * wn * t) * np.sin(wd * t) / (m * wd),
                               atol=1e-9 / (m * wd))
