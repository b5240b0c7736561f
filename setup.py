"""Build: the kanegen package, its templates, and every committed model in generated/ compiled
as the extension kanegen.generated.<model>._kernels (Cython -> C, no fast-math)."""
from pathlib import Path

from Cython.Build import cythonize
from setuptools import Extension, setup

HERE = Path(__file__).parent
MODELS = sorted(p.name for p in (HERE / "generated").iterdir()
                if (p / "_kernels.pyx").is_file())
COMPILE_ARGS = ["-O2", "-Wno-unused-variable", "-Wno-unused-function",
                "-Wno-unused-but-set-variable"]

extensions = [Extension(f"kanegen.generated.{m}._kernels", [f"generated/{m}/_kernels.pyx"],
                        extra_compile_args=COMPILE_ARGS) for m in MODELS]

setup(
    packages=["kanegen", "kanegen.models", "kanegen.templates", "kanegen.generated"]
    + [f"kanegen.generated.{m}" for m in MODELS],
    package_dir={"kanegen": "kanegen", "kanegen.templates": "templates",
                 "kanegen.generated": "generated",
                 **{f"kanegen.generated.{m}": f"generated/{m}" for m in MODELS}},
    package_data={"kanegen.models": ["*.toml"], "kanegen.templates": ["*.h", "*.tmpl"],
                  **{f"kanegen.generated.{m}": ["*.c", "*.h", "*.txt", "*.pyx"] for m in MODELS}},
    ext_modules=cythonize(extensions, compiler_directives={"language_level": 3}, quiet=True),
    zip_safe=False,
)
