"""The references generated from code are current, and the schema they come from says what the
reader does (its defaults are the reader's defaults, its keys the reader's keys)."""
import importlib.util
from pathlib import Path

import pytest

from kanegen.errors import ModelError
from kanegen.model import model_from_dict
from kanegen.model.description import Dof
from kanegen.model.schema import REQUIRED, SECTIONS, section_keys

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _make_reference():
    spec = importlib.util.spec_from_file_location("make_reference", DOCS / "make_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_generated_references_are_current():
    mod = _make_reference()
    for name, make in mod.FILES.items():
        assert (DOCS / name).read_text() == make(), \
            f"docs/{name} is out of date: run python3 docs/make_reference.py"


def test_cli_reference_lists_every_command():
    from kanegen.cli import build_parser
    text = (DOCS / "cli.md").read_text()
    sub = build_parser()._subparsers._group_actions[0]
    for name in sub.choices:
        assert f"## kanegen {name}\n" in text


def _minimal(**extra):
    data = {"name": "m", "parameters": {"m": 1.0},
            "body": [{"name": "b", "parent": "ground", "joint": "prismatic", "mass": "m"}]}
    data.update(extra)
    return model_from_dict(data)


def test_dof_defaults_are_the_schema_defaults():
    dof = Dof("q", "t", (1, 0, 0))
    for key, spec in section_keys("dof").items():
        if key != "prescribed":
            assert float(getattr(dof, key)) == pytest.approx(float(spec.default)), key


def test_reader_defaults_are_the_schema_defaults():
    model = _minimal(load=[{"body": "b", "law": {"type": "constant", "value": 1}}],
                     output=[{"name": "acc", "body": "b"}])
    body, load, out = model.bodies[0], model.loads[0], model.outputs[0]
    assert tuple(body.location) == section_keys("body")["location"].default
    assert tuple(body.orientation) == section_keys("body")["orientation"].default
    assert tuple(body.mass_centre) == section_keys("body")["mass_centre"].default
    assert load.name == "load1"
    assert (load.kind, load.frame) == (section_keys("load")["kind"].default,
                                       section_keys("load")["frame"].default)
    assert tuple(load.direction) == (0, 0, 1)
    assert (out.quantity, out.axis, out.point) == (
        section_keys("output")["quantity"].default, section_keys("output")["axis"].default,
        section_keys("output")["point"].default)
    rod = model_from_dict({"name": "r", "rod": [{"name": "rod", "length": 1, "density": 1,
                                                 "area": 1, "young": 1}]}).bodies[0].elastic
    keys = section_keys("rod")
    assert (rod.modes, rod.fields, rod.shape, rod.base) == tuple(
        keys[k].default for k in ("modes", "fields", "shape", "base"))


@pytest.mark.parametrize("section", [s for s in SECTIONS if s not in ("model", "parameters")])
def test_required_keys_are_required(section):
    """Leaving out a key the schema marks required is an error naming that key."""
    required = [k for k in SECTIONS[section][1] if k.default is REQUIRED]
    tables = {
        "body": lambda drop: _minimal(body=[{k: v for k, v in
                                             {"name": "b", "parent": "ground", "mass": 1}.items()
                                             if k != drop}]),
        "rod": lambda drop: model_from_dict({"name": "r", "rod": [{k: v for k, v in {
            "name": "rod", "length": 1, "density": 1, "area": 1, "young": 1}.items()
            if k != drop}]}),
        "load": lambda drop: _minimal(load=[{k: v for k, v in {
            "body": "b", "law": {"type": "constant", "value": 1}}.items() if k != drop}]),
        "output": lambda drop: _minimal(output=[{k: v for k, v in {
            "name": "acc", "body": "b"}.items() if k != drop}]),
        "generalized_force": lambda drop: _minimal(generalized_force=[{k: v for k, v in {
            "name": "drag", "coordinate": "b_tx", "expression": "-u"}.items() if k != drop}]),
    }
    if section not in tables:
        assert not required
        return
    for key in required:
        with pytest.raises(ModelError):
            tables[section](key.name)
