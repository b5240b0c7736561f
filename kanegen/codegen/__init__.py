"""Stage 3, code generation: Kane's equations -> C kernels, their metadata and a readable
listing, from the code templates in the top-level ``templates/``.

Writes ``<out>/<model>/``::

    <model>.h          sizes, tree arrays, input laws, the sources hash
    <model>_model.h    model-specific symbolic parts (joint kinematics with CSE, inertia,
                       joint forces, loads, gravity and base motion)
    <model>.c          the real kernels and integrators: the extension ``_kernels``
    <model>_cs.c       the same kernels for double complex (exact complex-step derivatives):
                       the extension ``_kernels_cs``, compiled when first needed
    metadata.json      names, defaults, units, provenance (read at load time, not compiled)
    __init__.py        ``model`` = CompiledModel of the kernels
    equations.txt      readable per-body listing of every symbolic quantity (review diffs)

The generic parts -- the tree assembly (kg_tree.h, kg_equations.h or kg_explicit.h for rod
models, kg_rhs.h, kg_laws.h, kg_aba.h), the integrators (kg_integrate.h), the exact
derivatives and the extension interface (kg_real_part.h, kg_complex_part.h, kg_table.h,
kg_module.h) -- are included from templates/ at build time, not copied; the one Python wrapper
of every model is kanegen.kernel_wrapper.

Output is byte-for-byte deterministic (no set or dict iteration on unordered data, symbols
named after the model's own names, CSE per body).

Modules: :mod:`~kanegen.codegen.printer` (C printer, templates, shared pieces),
:mod:`~kanegen.codegen.rigid` and :mod:`~kanegen.codegen.rods` (the two emitters),
:mod:`~kanegen.codegen.files` (render, generate, source hashes).
"""
from .files import (  # noqa: F401
    GENERATED_MARK,
    check_output_folder,
    code_file_names,
    code_hash,
    generate,
    installed_generated_dirs,
    is_model_folder,
    render,
    sources_hash,
    stamped_hash,
    written_by_kanegen,
)
from .printer import (  # noqa: F401
    KanegenCPrinter,
    cse_block,
    header_lines,
    include_lines,
    load_template,
    parameter_locals,
    provenance,
    template_dir,
    template_headers,
    template_snippets,
    used_symbols,
)
from .rigid import (  # noqa: F401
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
    render_rods,
    rod_listing,
)
