"""Stage 2, the derivation: the body tree as arrays (:mod:`~kanegen.derive.topology`), joint
kinematics with SymPy mechanics, the one SymPy adapter (:mod:`~kanegen.derive.kinematics`),
Kane's equations in tree form (:mod:`~kanegen.derive.kane`), elastic rods
(:mod:`~kanegen.derive.elastic`), and SymPy's own ``KanesMethod`` as an independent
reference (:mod:`~kanegen.derive.reference`).
"""
from .kane import FORCE_KINDS, KaneEquations, derive  # noqa: F401
from .topology import Topology, build_topology  # noqa: F401
