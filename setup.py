"""Build: the kanegen package with its one compiled wrapper (kanegen.kernel_wrapper, Cython),
its templates, and every committed model in generated/ as two plain C extensions,
kanegen.generated.<model>._kernels (the real kernels) and ._kernels_cs (the complex-step copy).
No -ffast-math."""
from pathlib import Path

import numpy

from Cython.Build import cythonize
from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).parent
MODELS = sorted(p.name for p in (HERE / "generated").iterdir()
                if (p / "metadata.json").is_file() and (p / f"{p.name}.c").is_file())
WARNINGS = ["-Wno-unused-variable", "-Wno-unused-function", "-Wno-unused-but-set-variable"]
# as kanegen.build compiles a user's model: the real kernels at -O2, the complex-step copy at
# -O1 (as fast at run time, 40 % of the compile time)
REAL_ARGS = ["-O2", "-fwrapv", "-fno-strict-aliasing"] + WARNINGS
COMPLEX_ARGS = ["-O1", "-fwrapv", "-fno-strict-aliasing"] + WARNINGS


class BuildExt(build_ext):
    """Without the debug information (-g) and -O3 of Python's own CFLAGS: each extension
    gets only its own optimisation level, and the large generated kernels compile faster."""

    def build_extensions(self):
        cmd = self.compiler.compiler_so
        self.compiler.compiler_so = [a for a in cmd if a != "-g" and not a.startswith("-O")]
        super().build_extensions()


# the wrapper reads and makes arrays through numpy's C API (the per-call path of the rhs)
wrapper = cythonize([Extension("kanegen.kernel_wrapper", ["kanegen/kernel_wrapper.pyx"],
                               include_dirs=["templates", numpy.get_include()],
                               define_macros=[("NPY_NO_DEPRECATED_API",
                                               "NPY_1_7_API_VERSION")],
                               extra_compile_args=["-O2"])],
                    compiler_directives={"language_level": 3}, quiet=True)
HEADERS = sorted(str(p) for p in Path("templates").glob("kg_*.h"))
# depends: a changed header (the model's own or a generic one) rebuilds the extension
models = [Extension(f"kanegen.generated.{m}.{module}", [f"generated/{m}/{source}"],
                    include_dirs=[f"generated/{m}", "templates"], extra_compile_args=args,
                    depends=[f"generated/{m}/{m}.h", f"generated/{m}/{m}_model.h"] + HEADERS)
          for m in MODELS
          for module, source, args in (("_kernels", f"{m}.c", REAL_ARGS),
                                       ("_kernels_cs", f"{m}_cs.c", COMPLEX_ARGS))]

setup(
    packages=find_packages(include=["kanegen", "kanegen.*"])
    + ["kanegen.templates", "kanegen.generated"] + [f"kanegen.generated.{m}" for m in MODELS],
    package_dir={"kanegen": "kanegen", "kanegen.templates": "templates",
                 "kanegen.generated": "generated",
                 **{f"kanegen.generated.{m}": f"generated/{m}" for m in MODELS}},
    package_data={"kanegen.models": ["*.toml"], "kanegen.templates": ["*.h", "*.tmpl"],
                  **{f"kanegen.generated.{m}": ["*.c", "*.h", "*.txt", "*.json"]
                     for m in MODELS}},
    ext_modules=wrapper + models,
    cmdclass={"build_ext": BuildExt},
    zip_safe=False,
)
