"""The articulated-body rhs (templates/kg_aba.h) against the mass matrix and forcing it must
invert: qdd = M^-1 F on every bundled rigid model and on trees with every joint type, force
kind and prescribed motion; its exact (complex-step) Jacobian against central differences."""
import numpy as np
import pytest
from test_kane_vs_sympy import MIXED

import kanegen

# every joint type on one branched tree: a floating base (free, 6 DOF), a welded body carrying
# a child, rotations in a zyx sequence, a planar joint, an oblique revolute axis, a prismatic
# joint and a 'dofs' list; joint springs, dampers, friction and cubic springs; gravity
ALL_JOINTS = """
name = "all_joints"
gravity = [0.0, 0.0, "-g"]
[parameters]
g = 9.81
k = 30.0
[[body]]
name = "base"
parent = "ground"
joint = "free"
mass = 3.0
mass_centre = [0.02, -0.01, 0.05]
inertia = [[0.30, 0.01, 0.00], [0.01, 0.25, 0.02], [0.00, 0.02, 0.20]]
[body.dof]
base_tz = { stiffness = "k", damping = 0.3 }
base_rx = { stiffness = "2*k", damping = 0.1 }
[[body]]
name = "weld"
parent = "base"
joint = "fixed"
location = [0.2, 0.0, 0.1]
orientation = [0.1, 0.2, 0.3]
mass = 0.5
mass_centre = [0.05, 0.0, 0.0]
inertia = [0.01, 0.02, 0.015]
[[body]]
name = "wrist"
parent = "weld"
joint = "rotations"
sequence = "zyx"
location = [0.1, 0.05, 0.0]
mass = 0.4
mass_centre = [0.0, 0.1, 0.02]
inertia = [0.004, 0.003, 0.005]
[body.dof]
wrist_rx = { stiffness = 5.0, damping = 0.05 }
[[body]]
name = "slider"
parent = "base"
joint = "planar"
normal = "y"
location = [-0.2, 0.1, 0.0]
mass = 0.8
mass_centre = [0.03, 0.0, -0.04]
inertia = [0.02, 0.03, 0.025]
[body.dof]
slider_tx = { stiffness = "k", friction = 0.2, friction_velocity = 0.05 }
[[body]]
name = "arm"
parent = "slider"
joint = "revolute"
axis = [1, 2, 2]
location = [0.0, 0.0, -0.3]
mass = 0.6
mass_centre = [0.0, 0.0, -0.15]
inertia = [0.01, 0.012, 0.003]
[body.dof]
arm_r = { stiffness = 4.0, cubic_stiffness = 20.0 }
[[body]]
name = "piston"
parent = "arm"
joint = "prismatic"
axis = "z"
location = [0.0, 0.0, -0.3]
mass = 0.2
inertia = [0.001, 0.001, 0.0005]
[body.dof]
piston_tz = { stiffness = 50.0, damping = 0.2 }
[[body]]
name = "tail"
parent = "ground"
joint = "dofs"
dofs = ["ty", "rz", "rx"]
location = [1.0, 0.0, 0.0]
mass = 0.3
mass_centre = [0.1, 0.0, 0.0]
inertia = [0.002, 0.003, 0.003]
"""


def _check(model, seed, trials=4):
    """rhs = (u, M^-1 F) at random states, times and the model's own inputs: the backward
    error of the articulated-body accelerations in M qdd = F at rounding level (1e-14), and
    their difference from LAPACK's solve within 1e-12 of the largest acceleration times the
    mass matrix's condition number (both solutions carry rounding amplified by it); the exact
    Jacobian against central differences of the real kernels."""
    rng = np.random.default_rng(seed)
    p = model.param_vector()
    for _ in range(trials):
        q, u, t = rng.normal(0, 0.4, model.n), rng.normal(0, 1.0, model.n), rng.uniform(0, 2)
        w = model.input_vector(t, p)
        M, F = model.mass_matrix(q, p, t), model.forcing(q, u, t, p, w)
        dx = model.rhs(t, np.r_[q, u], p, w)
        np.testing.assert_array_equal(dx[:model.n], u)
        qdd = dx[model.n:]
        backward = np.linalg.norm(M @ qdd - F) / (np.linalg.norm(M) * np.linalg.norm(qdd)
                                                  + np.linalg.norm(F))
        assert backward < 1e-14, backward
        reference = np.linalg.solve(M, F)
        forward = np.abs(qdd - reference).max() / np.abs(reference).max()
        assert forward < 1e-12 * np.linalg.cond(M), (forward, np.linalg.cond(M))
    x = np.r_[q, u]
    J = model.jacobian(t, x, p, w)
    np.testing.assert_allclose(J, model.jacobian(t, x, p, w, exact=False), rtol=0,
                               atol=1e-6 * np.abs(J).max())


@pytest.mark.parametrize("name", ["pendulum", "double_pendulum", "chain4", "human13"])
def test_bundled_rigid_models(name):
    _check(kanegen.load(name), seed=len(name))


def test_every_joint_type_on_a_branched_tree(build_model):
    model = build_model(ALL_JOINTS, "all_joints")
    assert model.n == 6 + 3 + 3 + 1 + 1 + 3
    _check(model, seed=3)


def test_prescribed_motion_loads_and_base_vibration(build_model):
    """The MIXED tree of the KanesMethod comparison: a prescribed spin (its accelerations in
    the joint terms), loads in ground and body axes, oblique gravity and a vibrating base."""
    _check(build_model(MIXED, "mixed"), seed=5)


def test_a_model_leaving_a_velocity_kind_out_keeps_the_mass_matrix_solve(build_model):
    """With a prescribed rotation and Coriolis terms switched off the forcing is no longer one
    Newton-Euler pass; the rhs then solves M du/dt = F (and still equals it)."""
    text = MIXED.replace('name = "mixed"', 'name = "mixed_nc"\neffects = ["large_motion", '
                         '"gravity", "centrifugal", "viscous_damping", "coulomb_friction", '
                         '"cubic_stiffness"]')
    model = build_model(text, "mixed_nc")
    assert "coriolis" not in model.kinds
    _check(model, seed=9)


def test_the_coordinate_runs_the_factorisation_walks():
    """Each coordinate's run starts at the first of the consecutive coordinates (each the
    parent of the next) that end at it: a six-DOF body is one run, a branch starts a new one."""
    from kanegen.codegen.rigid import dof_runs
    #        base 0-5, a child 6-7 on 5, a branch 8 on 3, a root 9, its child 10
    parent = [-1, 0, 1, 2, 3, 4, 5, 6, 3, -1, 9]
    assert dof_runs(parent) == [0, 0, 0, 0, 0, 0, 0, 0, 8, 9, 9]
    assert dof_runs([-1, -1, -1]) == [0, 1, 2]


@pytest.mark.parametrize("name", ["rod_chain2", "rod_chain3"])
def test_rod_models_solve_their_mass_matrix(name):
    """The rod chains' explicit equations take the mass-matrix path (L^T D L along one run)."""
    _check(kanegen.load(name), seed=len(name), trials=2)


def test_a_branched_tree_on_the_mass_matrix_path(build_model):
    """Every joint type on a branched tree (runs that end where a branch starts), a prescribed
    spin and the Coriolis terms left out: the factorisation walks the runs of each branch."""
    text = ALL_JOINTS.replace('name = "all_joints"', 'name = "all_joints_nc"\neffects = ['
                              '"large_motion", "gravity", "centrifugal", "viscous_damping", '
                              '"coulomb_friction", "cubic_stiffness"]')
    text += '[body.dof]\ntail_rz = { prescribed = { type = "constant_rate", rate = 2.0 } }\n'
    model = build_model(text, "all_joints_nc")
    assert "coriolis" not in model.kinds and model.n == 16
    _check(model, seed=11)
