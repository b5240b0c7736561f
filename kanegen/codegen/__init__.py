"""Stage 3, code generation: Kane's equations -> C kernels, a Cython wrapper and a readable
listing, from the code templates in the top-level ``templates/``.

Writes ``<out>/<model>/``::

    <model>.c          driver: sizes, tree arrays, input laws; instantiates the kernels for
                       double and for double complex (complex-step derivatives)
    <model>_model.h    model-specific symbolic parts (joint kinematics with CSE, inertia,
                       joint forces, loads, gravity and base motion)
    kg_tree.h, kg_equations.h, kg_rhs.h, kg_laws.h   the generic tree assembly (copied from
                       templates/; kg_explicit.h instead of kg_equations.h for rod models)
    kg_integrate.h     the adaptive Dormand-Prince integrator in C (copied from templates/)
    _kernels.pyx       Cython wrapper with the model's metadata
    __init__.py        ``model`` = CompiledModel of the kernels
    equations.txt      readable per-body listing of every symbolic quantity (review diffs)

Output is byte-for-byte deterministic (no set or dict iteration on unordered data, symbols
named after the model's own names, CSE per body).

Modules: :mod:`~kanegen.codegen.printer` (C printer, templates, shared pieces),
:mod:`~kanegen.codegen.rigid` and :mod:`~kanegen.codegen.rods` (the two emitters),
:mod:`~kanegen.codegen.files` (render, generate, source hashes).
"""
from .files import (  # noqa: F401
    GENERATED_MARK,
    check_output_folder,
    code_hash,
    generate,
    installed_generated_dirs,
    render,
    sources_hash,
    written_by_kanegen,
)
from .printer import (  # noqa: F401
    KanegenCPrinter,
    cse_block,
    header_lines,
    include_lines,
    load_template,
    parameter_locals,
    template_dir,
    template_snippets,
    used_symbols,
)
from .rigid import (  # noqa: F401
    TEMPLATE_FILES,
    driver_and_package,
    input_blocks,
    law_call,
    law_text,
    listing,
    model_metadata,
    render_rigid,
)
from .rods import (  # noqa: F401
    LARGE_EXPLICIT_HEADER,
    ROD_TEMPLATE_FILES,
    render_rods,
    rod_listing,
)
