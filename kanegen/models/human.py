"""Variants of the bundled 13-segment seated human (seed 002) for studies and tests.

``variant_text(kind)`` returns model-file text derived from ``human13.toml``:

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

import re

import numpy as np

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
    return text.replace('damping = "c_lumbar_z" }',
                        f'damping = "c_lumbar_z", cubic_stiffness = {k3} }}')


def trunk_accelerometers(kind: str = "trunk_chain") -> str:
    """Model file text: a variant (default the trunk chain) with vertical accelerometers
    (absolute acceleration, m/s^2) on the trunk segments, named in ACCELEROMETERS."""
    return variant_text(kind) + "".join(
        f'\n[[output]]\nname = "{ch}"\nbody = "{body}"\nquantity = "acceleration"\n'
        'axis = "z"\n' for ch, body in ACCELEROMETERS.items())


def variant_text(kind: str) -> str:
    """Model file text of a study variant, derived from the bundled human13.toml."""
    text = model_path("human13").read_text()
    if kind == "human13":
        return text
    if kind in ("legs_on_seat", "limbs_supported"):
        text = text.replace('name = "human13"', f'name = "human13_{kind}"')
        for side in ("a", "b"):
            text = text.replace(f'name = "upper_leg_{side}"\nparent = "lower_torso"',
                                f'name = "upper_leg_{side}"\nparent = "ground"')
            if kind == "limbs_supported":
                text = text.replace(f'name = "upper_arm_{side}"\nparent = "upper_torso"',
                                    f'name = "upper_arm_{side}"\nparent = "ground"')
        return text
    if kind == "trunk_chain":
        text = text.replace('name = "human13"', 'name = "human13_trunk_chain"')
        blocks = re.split(r"\n(?=\[\[body\]\]|\[\[load\]\]|\[ground_motion\])", text)
        keep = []
        for block in blocks:
            if block.startswith("[[body]]"):
                name = re.search(r'name = "(\w+)"', block).group(1)
                if name not in TRUNK:
                    continue
                block = block.replace('joint = "free"\nsequence = "xyz"',
                                      'joint = "dofs"\ndofs = ["tz"]')
                block = "\n".join(line for line in block.splitlines()
                                  if not re.match(rf"{name}_(tx|ty|rx|ry|rz) =", line))
                # the vertical chain of the reference: segments stacked on one vertical line
                block = re.sub(r"location = \[[^\]]*\]", "location = [0, 0, 0]", block)
                block = re.sub(r"mass_centre = \[[^\]]*\]", "mass_centre = [0, 0, 0]", block)
            keep.append(block)
        return "\n".join(keep)
    raise ValueError(f"unknown human13 variant '{kind}'; expected one of {', '.join(VARIANTS)}")
