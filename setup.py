"""The one compiled part of the project: the flight core's inner loop (sim_vehicle/core/_kernel.c).

Everything else is declared in pyproject.toml. The extension is optional: without a C compiler
the install goes on and the emulator runs on its pure-Python backends (slower, same flights).
-ffp-contract=off: no fused multiply-add, so the C loop rounds exactly as the Python code does.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "sim_vehicle.core._kernel",
            sources=["sim_vehicle/core/_kernel.c"],
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
)
