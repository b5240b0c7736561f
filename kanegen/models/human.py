"""Variants of the bundled 13-segment seated human (seed 002) for studies and tests.

``variant(kind)`` makes a variant of ``human13.toml`` by model edits
(:mod:`kanegen.model.edits`), ``variant_text(kind)`` its model-file text:

* ``human13`` -- the bundled model (the seed's tree: legs on the pelvis, arms on the upper torso);
* ``legs_on_seat`` -- the thighs carried by the seat (ground) instead of the pelvis, the
  posture of a seated subject whose thighs rest on the cushion;
* ``limbs_supported`` -- thighs carried by the seat and upper arms by armrests (both on the
  ground), so the Table 5 seat spring carries the trunk alone, as in the seed's vertical
  analysis;
* ``trunk_chain`` -- the five trunk segments with vertical translations only, stacked on one
  vertical line (the 5-DOF chain of ../shared/reference, limbs omitted).

``trunk_accelerometers()`` is the trunk chain with a vertical accelerometer ``[[output]]`` on
each trunk segment but the neck (pelvis, lumbar, chest, head), as a vibration test would
instrument a seated subject.
"""
from __future__ import annotations

import tomllib

import numpy as np

from ..model import Model, to_toml
from ..model.edits import (
    add_output,
    keep_bodies,
    renamed,
    reparent,
    restrict_joint,
    set_body,
    set_dof,
)
from . import model_path

TRUNK = ("lower_torso", "center_torso", "upper_torso", "neck", "head")
VARIANTS = ("human13", "legs_on_seat", "limbs_supported", "trunk_chain")
ACCELEROMETERS = {"pelvis_acc_z": "lower_torso", "lumbar_acc_z": "center_torso",
                  "chest_acc_z": "upper_torso", "head_acc_z": "head"}


def seat_sweep(t):
    """A seat-vibration test signal (m/s^2) on the uniform grid t (s): a sine sweeping 2 -> 9 Hz
    whose amplitude grows from 1 to 6 m/s^2 over the record."""
    t = np.asarray(t, dtype=float)
    rate = 1.0 / (t[1] - t[0])
    return (1 + 5 * t / t[-1]) * np.sin(2 * np.pi * np.cumsum(2 + 7 * t / t[-1]) / rate)


def stiff_lumbar(text: str, k3: float) -> str:
    """Model text with a cubic spring k3 (N/m^3) added to the lumbar joint's vertical spring
    (the 'nonlinear spine spring' of the hidden-effect studies)."""
    model = set_dof(Model.from_dict(tomllib.loads(text)), "center_torso", "center_torso_tz",
                    cubic_stiffness=float(k3))
    return to_toml(model.to_dict())


def trunk_accelerometers(kind: str = "trunk_chain") -> str:
    """Model file text: a variant (default the trunk chain) with vertical accelerometers
    (absolute acceleration, m/s^2) on the trunk segments, named in ACCELEROMETERS."""
    model = variant(kind)
    for channel, body in ACCELEROMETERS.items():
        model = add_output(model, channel, body, "acceleration", "z")
    return to_toml(model.to_dict())


def variant(kind: str) -> Model:
    """A study variant of the bundled human13.toml (see the module docstring), as model edits."""
    model = Model.from_file(model_path("human13"))
    if kind == "human13":
        return model
    if kind not in VARIANTS:
        raise ValueError(f"unknown human13 variant '{kind}'; expected one of "
                         f"{', '.join(VARIANTS)}")
    model = renamed(model, f"human13_{kind}")
    if kind in ("legs_on_seat", "limbs_supported"):
        carried = ["upper_leg_a", "upper_leg_b"]
        if kind == "limbs_supported":
            carried += ["upper_arm_a", "upper_arm_b"]
        for body in carried:
            model = reparent(model, body, "ground")
        return model
    # trunk_chain: the vertical chain of the reference, segments stacked on one vertical line
    model = keep_bodies(model, TRUNK)
    for body in TRUNK:
        model = restrict_joint(model, body, ["tz"])
        model = set_body(model, body, location=[0, 0, 0], mass_centre=[0, 0, 0])
    return model


def variant_text(kind: str) -> str:
    """Model file text of a study variant (the bundled file itself for ``human13``)."""
    if kind == "human13":
        return model_path("human13").read_text()
    return to_toml(variant(kind).to_dict())
