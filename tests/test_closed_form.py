"""Physics against closed-form truths: hand-derived equations, small-oscillation frequencies."""
import numpy as np
import pytest

import kanegen


def double_pendulum_closed_form(q, u, m1, m2, l1, l2, g):
    """Two uniform rods about parallel y axes (hand-derived Lagrange equations in absolute
    angles from the downward vertical, then mapped to the model's relative joint angles
    theta1, theta2 = phi2 - phi1 by the constant Jacobian T)."""
    T = np.array([[1.0, 0.0], [1.0, 1.0]])
    th1, th2 = T @ q
    w1, w2 = T @ u
    I1, I2 = m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12
    c = np.cos(th1 - th2)
    s = np.sin(th1 - th2)
    M = np.array([[I1 + m1 * l1 ** 2 / 4 + m2 * l1 ** 2, m2 * l1 * l2 / 2 * c],
                  [m2 * l1 * l2 / 2 * c, I2 + m2 * l2 ** 2 / 4]])
    F = np.array([-m2 * l1 * l2 / 2 * s * w2 ** 2 - (m1 / 2 + m2) * g * l1 * np.sin(th1),
                  m2 * l1 * l2 / 2 * s * w1 ** 2 - m2 * g * l2 / 2 * np.sin(th2)])
    return T.T @ M @ T, T.T @ F


def test_double_pendulum_equals_hand_derivation():
    model = kanegen.load("double_pendulum")
    par = model.parameters
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, u = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)
        M_ref, F_ref = double_pendulum_closed_form(q, u, par["m1"], par["m2"], par["l1"],
                                                   par["l2"], par["g"])
        np.testing.assert_allclose(model.mass_matrix(q), M_ref, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(model.forcing(q, u), F_ref, rtol=1e-13, atol=1e-13)


def test_pendulum_small_oscillation_frequency():
    model = kanegen.load("pendulum")
    lin = model.linearize()
    f, _ = lin.undamped_modes()
    g, length = model.parameters["g"], model.parameters["l"]
    assert f[0] == pytest.approx(np.sqrt(g / length) / (2 * np.pi), rel=1e-12)
    np.testing.assert_allclose(lin.q0, [0.0], atol=1e-14)


SPRING_MASS = """
name = "two_mass"
description = "ground -k1- m1 -k2- m2, vertical, no gravity"
[parameters]
m1 = 2.0
m2 = 1.0
k1 = 300.0
k2 = 200.0
c1 = 1.5
[[body]]
name = "first"
parent = "ground"
joint = "prismatic"
axis = "z"
mass = "m1"
[body.dof]
first_tz = { stiffness = "k1", damping = "c1" }
[[body]]
name = "second"
parent = "first"
joint = "prismatic"
axis = "z"
mass = "m2"
[body.dof]
second_tz = { stiffness = "k2" }
"""


def test_two_mass_spring_modes_closed_form(build_model):
    model = build_model(SPRING_MASS, "two_mass")
    lin = model.linearize()
    m1, m2, k1, k2 = 2.0, 1.0, 300.0, 200.0
    # relative coordinates: q1 = z1, q2 = z2 - z1
    np.testing.assert_allclose(lin.M, [[m1 + m2, m2], [m2, m2]], rtol=1e-14)
    np.testing.assert_allclose(lin.K, [[k1, 0], [0, k2]], rtol=1e-12)
    np.testing.assert_allclose(lin.C, [[1.5, 0], [0, 0]], rtol=1e-12, atol=1e-14)
    # det(K - w^2 M) = 0 in absolute coordinates
    a, b, c = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    w2 = np.sort(np.roots([a, b, c]).real)
    f, _ = lin.undamped_modes()
    np.testing.assert_allclose(f, np.sqrt(w2) / (2 * np.pi), rtol=1e-12)
