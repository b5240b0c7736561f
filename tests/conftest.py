import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

# Keep user-model builds of the test run out of the user's cache, shared across the session.
os.environ.setdefault("KANEGEN_CACHE", tempfile.mkdtemp(prefix="kanegen-test-cache-"))
# Test builds at -O0: gcc takes half the time, and without -ffast-math or FMA contraction the
# kernels compute the same bits (checked on chain4: M, rhs and Jacobian). CI reruns the
# numerical-agreement tests at -O2 (KANEGEN_OPT=-O2).
os.environ.setdefault("KANEGEN_OPT", "-O0")

REPO = Path(__file__).resolve().parent.parent
MODELS = REPO / "kanegen" / "models"


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def build_model(tmp_path_factory):
    """Write TOML text to a file, generate and compile it; returns the CompiledModel."""
    import kanegen
    cache = {}

    def _build(text, name="model"):
        if text in cache:
            return cache[text]
        folder = tmp_path_factory.mktemp("models")
        path = folder / f"{name}.toml"
        path.write_text(text)
        model = kanegen.load(path, out_dir=folder / "generated")
        cache[text] = model
        return model
    return _build


# ---------------------------------------------------------------------------------------------
# the shared models: one text each, the values a test needs given as parameter values
# ---------------------------------------------------------------------------------------------
# The 1-DOF oscillator of the tests: a 2 kg cart on a spring (800 N/m) and a damper (2 N s/m)
# along x -- the user's model of the diagnoses, written to their files as it is.
OSCILLATOR = """
name = "osc"
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 800.0, unit = "N/m" }
c = { value = 2.0, unit = "N s/m" }
[[body]]
name = "cart"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
cart_tx = { stiffness = "k", damping = "c" }
"""

# The same cart as a test rig, the one compiled 1-DOF model of the suite: Coulomb friction
# (level Fc, smoothing speed 0.05 m/s) and a cubic spring (k3) in its joint law, both zero by
# default (the hidden effects of the diagnoses); a force 'drive' along x, a linear sine sweep
# 1 -> 30 Hz over 8 s of amplitude A (0 by default: a measured input drives it); the ground's
# acceleration along x (zero by its law: an input of the FRFs); the cart's acceleration as
# the output 'cart_acc'.
OSCILLATOR_RIG = OSCILLATOR.replace('name = "osc"', 'name = "oscillator"').replace(
    'damping = "c" }', 'damping = "c", friction = "Fc", friction_velocity = 0.05, '
    'cubic_stiffness = "k3" }').replace(
    "[[body]]", 'Fc = { value = 0.0, unit = "N" }\nk3 = { value = 0.0, unit = "N/m^3" }\n'
    'A = { value = 0.0, unit = "N" }\n[[body]]') + """
[[load]]
name = "drive"
body = "cart"
direction = "x"
law = { type = "sweep", amplitude = "A", f_start = 1.0, f_end = 30.0, duration = 8.0 }
[ground_motion]
direction = "x"
acceleration = { type = "harmonic", amplitude = 0.0, frequency = 1.0 }
[[output]]
name = "cart_acc"
body = "cart"
quantity = "acceleration"
axis = "x"
"""

# the base-excited, sweep-driven oscillator of the closed-form analysis tests, as values of
# the rig: 4 kg, 6000 N/m, 30 N s/m, a 10 N sweep
SDOF = {"m": 4.0, "k": 6000.0, "c": 30.0, "A": 10.0}


@pytest.fixture(scope="session")
def oscillator(build_model):
    """The compiled test rig :data:`OSCILLATOR_RIG`."""
    return build_model(OSCILLATOR_RIG, "oscillator")


# Five equal masses (m = 1.5 kg) in a fixed-free chain of equal springs (k = 900 N/m), damper
# i of c = i*2 N s/m (c = 0: undamped), on a ground moving along x; forced at the tip.
N_MASS, M_VAL, K_VAL = 5, 1.5, 900.0
CHAIN = """
name = "reduction_chain"
description = "five equal masses in a fixed-free chain of equal springs; damper i is i*c"
[parameters]
m = { value = 1.5, unit = "kg" }
k = { value = 900.0, unit = "N/m" }
c = { value = 2.0, unit = "N s/m" }
[ground_motion]
direction = "x"
acceleration = { type = "harmonic", amplitude = 0.0, frequency = 1.0 }
""" + "".join(f"""
[[body]]
name = "m{i}"
parent = "{'ground' if i == 1 else f'm{i - 1}'}"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
m{i}_tx = {{ stiffness = "k", damping = "{i}*c" }}
""" for i in range(1, N_MASS + 1))
TIP_IN, TIP_OUT = "force:m5:x", "m5.displacement.x"
BAND = np.linspace(0.2, 12.0, 300)   # Hz: around the chain's five resonances (1.1 - 7.5 Hz)


@pytest.fixture(scope="session")
def chain(build_model):
    """The compiled 5-mass chain :data:`CHAIN`."""
    return build_model(CHAIN, "reduction_chain")


# A pendulum of 1 kg on 0.8 m with a small damper at its pivot (large motion, gravity): the
# hidden drag and sensor-fault tests' swing; SWING_ACCELEROMETER adds an accelerometer on the
# bob along the ground x axis
SWING = """name = "swing"
gravity = [0, 0, "-g"]
effects = ["large_motion", "gravity", "viscous_damping"]
[parameters]
m = { value = 1.0, unit = "kg" }
l = { value = 0.8, unit = "m" }
g = { value = 9.81, unit = "m/s^2" }
c = { value = 0.01, unit = "N m s/rad" }
[[body]]
name = "bob"
parent = "ground"
joint = "revolute"
axis = "y"
mass = "m"
mass_centre = [0, 0, "-l"]
inertia = [0.001, 0.001, 0.001]
[body.dof]
bob_ry = { damping = "c" }
"""
SWING_ACCELEROMETER = """
[[output]]
name = "bob_acc"
body = "bob"
point = [0, 0, -0.8]
quantity = "acceleration"
axis = "x"
"""
