"""The tree kernels against an independent formulation: SymPy's KanesMethod + lambdify."""
import numpy as np
import pytest

from kanegen.derive.reference import lambdified
from kanegen.model import read_model

# SymPy's own Kane expansion takes a minute: a study .ci/run runs on -O2 builds, as users get them
pytestmark = pytest.mark.slow

# Every joint and force kind on a small tree: translation + rotation joint with all joint
# forces, a prescribed spin, an oblique revolute axis, loads in ground and body axes,
# oblique gravity and a vibrating base. Small enough for SymPy's own Kane expansion.
MIXED = """
name = "mixed"
gravity = [0.4, -0.3, "-g"]
[parameters]
g = 9.81
m1 = 1.3
k = 40.0
c = 0.5
w = { value = 2.0, unit = "rad/s" }
[[body]]
name = "carrier"
parent = "ground"
joint = "dofs"
dofs = ["tz", "rx"]
location = [0.1, 0.2, 0.3]
mass = "m1"
mass_centre = [0.05, -0.1, 0.2]
inertia = [[0.2, 0.01, 0.02], [0.01, 0.3, -0.03], [0.02, -0.03, 0.25]]
[body.dof]
carrier_tz = { stiffness = "k", damping = "c", rest = 0.1 }
carrier_rx = { stiffness = "2*k", damping = "c", cubic_stiffness = 30.0, friction = 0.2, friction_velocity = 0.05 }
[[body]]
name = "rotor"
parent = "carrier"
joint = "dofs"
dofs = ["rz", "ry"]
location = [0.3, 0.1, -0.2]
orientation = [0.1, 0.0, 0.2]
mass = 0.7
mass_centre = [0.2, 0.03, 0.01]
inertia = [0.01, 0.05, 0.04]
[body.dof]
rotor_rz = { prescribed = { type = "constant_rate", rate = "w", initial = 0.3 } }
[[body]]
name = "tip"
parent = "rotor"
joint = "revolute"
axis = [1, 1, 0]
location = [0.4, 0, 0]
mass = 0.4
mass_centre = [0.1, 0.0, 0.05]
inertia = [0.003, 0.002, 0.004]
[[load]]
name = "push"
body = "tip"
point = [0.1, 0.02, 0]
direction = [0, 1, 1]
frame = "ground"
law = { type = "harmonic", amplitude = 2.0, frequency = 1.5 }
[[load]]
name = "twist"
body = "rotor"
kind = "torque"
direction = "x"
frame = "body"
law = { type = "constant", value = 0.7 }
[ground_motion]
direction = [0, 0.6, 0.8]
acceleration = { type = "harmonic", amplitude = 3.0, frequency = 2.0 }
"""


@pytest.fixture(scope="module")
def mixed(build_model, tmp_path_factory):
    model = build_model(MIXED, "mixed")
    path = tmp_path_factory.mktemp("ref") / "mixed.toml"
    path.write_text(MIXED)
    return model, lambdified(read_model(path))


def test_mixed_model_matches_kanes_method(mixed):
    model, (M_ref, F_ref) = mixed
    rng = np.random.default_rng(7)
    p = model.param_vector()
    for _ in range(5):
        q, u, t = rng.normal(size=model.n), rng.normal(size=model.n), rng.uniform(0, 3)
        w = model.input_vector(t, p)
        M, F = model.mass_matrix(q, p, t), model.forcing(q, u, t, p, w)
        np.testing.assert_allclose(M, M_ref(q, p, t), rtol=1e-12, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(F, F_ref(q, u, t, p, w), rtol=1e-12,
                                   atol=1e-12 * np.abs(F).max())


def test_force_kinds_add_up_to_forcing(mixed):
    model, _ = mixed
    assert model.kinds == ["gravity", "velocity", "centrifugal", "coriolis", "euler",
                           "base_motion", "applied", "spring", "damper", "friction",
                           "cubic_spring"]
    rng = np.random.default_rng(3)
    q, u = rng.normal(size=model.n), rng.normal(size=model.n)
    terms = model.forcing_terms(q, u, 0.7)
    np.testing.assert_allclose(sum(terms.values()), model.forcing(q, u, 0.7), rtol=1e-12,
                               atol=1e-12)
    # each kind is what it says: e.g. no velocity term at rest without prescribed motion
    # (here the rotor spins, so check a kind that must vanish at u = 0: dampers)
    terms0 = model.forcing_terms(q, np.zeros(model.n), 0.7)
    assert np.all(terms0["damper"] == 0) and np.all(terms0["friction"] == 0)


@pytest.mark.parametrize("name", ["double_pendulum", "chain4"])
def test_bundled_models_match_kanes_method(name, repo):
    import kanegen
    model = kanegen.load(name)
    if name == "chain4":  # SymPy's expansion of 12 DOF is too slow for a test; use 2 links
        from kanegen.models import chain
        desc = chain(2).describe()
        model = kanegen.load(_write(desc, chain(2)))
    else:
        desc = read_model(repo / "kanegen" / "models" / f"{name}.toml")
    M_ref, F_ref = lambdified(desc)
    rng = np.random.default_rng(11)
    p = model.param_vector()
    for _ in range(3):
        q, u = rng.normal(size=model.n), rng.normal(size=model.n)
        np.testing.assert_allclose(model.mass_matrix(q), M_ref(q, p), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(model.forcing(q, u), F_ref(q, u, 0.0, p), rtol=1e-12,
                                   atol=1e-12)


def _write(desc, builder):
    import tempfile
    from pathlib import Path

    from kanegen.model import to_toml
    path = Path(tempfile.mkdtemp()) / f"{desc.name}.toml"
    path.write_text(to_toml(builder.to_dict()))
    return path
