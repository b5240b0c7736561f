"""Tree arrays of the seated human against the seed's (corrected) arrays."""
import json
from pathlib import Path

import pytest

from kanegen.derive.topology import build_topology
from kanegen.model import read_model

REPO = Path(__file__).resolve().parent.parent
REFERENCE = REPO.parent / "shared" / "reference" / "seed_tables.json"


@pytest.fixture(scope="module")
def topo():
    return build_topology(read_model(REPO / "kanegen" / "models" / "human13.toml"))


def test_human_lower_body_arrays(topo):
    L1 = [0, 1, 2, 3, 4, 1, 6, 1, 8, 3, 10, 3, 12]   # seed 002 (reference README reading)
    L2 = [0, 0, 1, 2, 3, 0, 1, 0, 1, 2, 3, 2, 3]
    if REFERENCE.is_file():
        conv = json.loads(REFERENCE.read_text())["human_body_13_segment"][
            "arrays_interpretation"]["corrected_huston_convention"]
        L1, L2 = conv["L1_adjacent_lower_body"], conv["L2_lower_of_lower"]
    assert list(topo.lower_body) == L1
    assert list(topo.lower_body_arrays(2)[1]) == L2
    assert topo.path(11) == [11, 10, 3, 2, 1, 0]       # the seed's Appendix (b) chain
    assert topo.n_dofs == 78 and topo.depth() == 5


def test_dof_tree(topo):
    # each body's six DOFs form a chain hanging off the parent's last DOF
    assert topo.dof_parent[:7] == (-1, 0, 1, 2, 3, 4, 5)
    assert topo.dof_parent[30] == 5          # body 6 (upper leg) hangs on body 1's last DOF
