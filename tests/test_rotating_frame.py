"""Centrifugal and Coriolis terms of a prescribed rotation against the closed form.

A point mass m on a turntable spinning at a constant rate W about z, free to slide in the
table's plane (x, y measured in the table) and held by springs k: in the rotating frame
    m (x'' - 2 W y' - W^2 x) = -k x,   m (y'' + 2 W x' - W^2 y) = -k y,
so the centrifugal force is m W^2 (x, y), the Coriolis force 2 m W (y', -x'), and the
small-oscillation frequencies split to sqrt(k/m) +- W (rotating frame).
"""
import numpy as np
import pytest

from kanegen.models import turntable as turntable_text

TURNTABLE = turntable_text(spin_rate=3.0)


@pytest.fixture(scope="module")
def turntable(build_model):
    return build_model(TURNTABLE, "turntable")


def test_centrifugal_and_coriolis_terms(turntable):
    m, W = 2.0, 3.0
    q, u = np.array([0.3, -0.2]), np.array([0.5, 0.7])
    terms = turntable.forcing_terms(q, u, t=0.4)
    np.testing.assert_allclose(terms["centrifugal"], m * W ** 2 * q, rtol=1e-13)
    np.testing.assert_allclose(terms["coriolis"], 2 * m * W * np.array([u[1], -u[0]]), rtol=1e-13)
    np.testing.assert_allclose(terms["velocity"], 0, atol=1e-13)
    np.testing.assert_allclose(terms["euler"], 0, atol=1e-13)     # constant rate


def test_coriolis_splits_the_modes(turntable):
    lin = turntable.linearize(q0=[0, 0])
    A, _ = lin.state_matrices()
    w = np.sort(np.abs(np.linalg.eigvals(A).imag))[::2]
    w0 = np.sqrt(800.0 / 2.0)
    np.testing.assert_allclose(w, [w0 - 3.0, w0 + 3.0], rtol=1e-12)


def test_switching_effects_off_removes_their_terms(build_model):
    text = turntable_text(3.0, name="turntable_nc", effects=["large_motion", "centrifugal"])
    no_coriolis = build_model(text, "turntable_nc")
    assert "coriolis" not in no_coriolis.kinds and "centrifugal" in no_coriolis.kinds
    q, u = np.array([0.3, -0.2]), np.array([0.5, 0.7])
    F = no_coriolis.forcing(q, u)
    np.testing.assert_allclose(F, 2.0 * 9.0 * q - 800.0 * q, rtol=1e-13)
    lin = no_coriolis.linearize(q0=[0, 0])
    f, _ = lin.undamped_modes()       # centrifugal softening alone: sqrt(k/m - W^2), twice
    np.testing.assert_allclose(f * 2 * np.pi, np.sqrt(400.0 - 9.0), rtol=1e-12)
