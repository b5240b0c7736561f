"""Bad input gets one clear error naming file, body and key."""
import pytest

from kanegen.errors import ModelError
from kanegen.model import read_model

GOOD_BODY = """
[[body]]
name = "arm"
parent = "ground"
joint = "revolute"
axis = "y"
mass = "m"
mass_centre = [0, 0, -0.5]
inertia = [0.1, 0.1, 0.01]
"""
HEAD = 'name = "bad"\n[parameters]\nm = 1.0\n'


def err(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        read_model(path)
    msg = str(info.value)
    assert str(path) in msg
    return msg


def test_unknown_parent(tmp_path):
    msg = err(tmp_path, HEAD + GOOD_BODY.replace('parent = "ground"', 'parent = "grond"'))
    assert "body 'arm'" in msg and "key 'parent'" in msg and "did you mean 'ground'" in msg


def test_cycle(tmp_path):
    text = HEAD + GOOD_BODY.replace('parent = "ground"', 'parent = "leg"') + GOOD_BODY.replace(
        'name = "arm"', 'name = "leg"').replace('parent = "ground"', 'parent = "arm"')
    msg = err(tmp_path, text)
    assert "cycle" in msg and "key 'parent'" in msg


def test_duplicate_names(tmp_path):
    msg = err(tmp_path, HEAD + GOOD_BODY + GOOD_BODY.replace('parent = "ground"', 'parent = "arm"'))
    assert "duplicate body name" in msg and "body 'arm'" in msg


def test_negative_mass(tmp_path):
    msg = err(tmp_path, HEAD + GOOD_BODY.replace('mass = "m"', "mass = -2.0"))
    assert "mass must be >= 0" in msg and "key 'mass'" in msg


def test_triangle_inequality(tmp_path):
    msg = err(tmp_path, HEAD + GOOD_BODY.replace("[0.1, 0.1, 0.01]", "[0.1, 0.02, 0.01]"))
    assert "triangle inequality" in msg and "key 'inertia'" in msg


def test_unknown_key_did_you_mean(tmp_path):
    msg = err(tmp_path, HEAD + GOOD_BODY.replace("mass_centre", "mass_center"))
    assert "key 'mass_center'" in msg and "did you mean 'mass_centre'" in msg


def test_missing_parameter(tmp_path):
    msg = err(tmp_path, 'name = "bad"\n' + GOOD_BODY)
    assert "unknown parameter 'm'" in msg and "key 'mass'" in msg


def test_unknown_joint_and_dof(tmp_path):
    msg = err(tmp_path, HEAD + GOOD_BODY.replace('"revolute"', '"revolut"'))
    assert "did you mean 'revolute'" in msg
    msg = err(tmp_path, HEAD + GOOD_BODY + '[body.dof]\narm_rz = { stiffness = 1.0 }\n')
    assert "no coordinate 'arm_rz'" in msg and "did you mean 'arm_ry'" in msg


def test_not_toml_and_missing_file(tmp_path):
    msg = err(tmp_path, "name = [unclosed")
    assert "not valid TOML" in msg
    with pytest.raises(ModelError, match="cannot read model file"):
        read_model(tmp_path / "nope.toml")


def test_singular_massless_chain(tmp_path):
    msg = err(tmp_path, HEAD + GOOD_BODY.replace('mass = "m"', "mass = 0").replace(
        "[0.1, 0.1, 0.01]", "[0, 0, 0]"))
    assert "singular mass matrix" in msg


def test_unknown_effect(tmp_path):
    msg = err(tmp_path, 'effects = ["gravty"]\n' + HEAD + GOOD_BODY)
    assert "did you mean 'gravity'" in msg
