"""A file written through kanegen.atomic is whole or not there: a failed check leaves the
target as it was and no temporary file behind."""
import pytest

from kanegen.atomic import write_atomic


def test_a_file_is_replaced_whole_or_left_alone(tmp_path):
    target = tmp_path / "model.toml"
    write_atomic(target, "first\n")
    assert target.read_text() == "first\n"
    write_atomic(target, "second\n")
    assert target.read_text() == "second\n"

    def refuse(tmp):
        assert tmp.read_text() == "third\n" and tmp.parent == tmp_path
        raise ValueError("not a model")
    with pytest.raises(ValueError, match="not a model"):
        write_atomic(target, "third\n", check=refuse)
    assert target.read_text() == "second\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.toml"]
