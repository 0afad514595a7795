"""yadelbm: a D3Q19 lattice Boltzmann fluid solver for coupling with DEM.

The compiled core (``yadelbm._core``) provides:

* ``Lattice`` -- a D3Q19 lattice in lattice units (dx = dt = 1, reference density 1) with BGK
  or TRT collision; periodic, wall (half-way bounce-back) and pressure boundaries (non-equilibrium
  extrapolation, Guo, Zheng & Shi 2002, imposing the density at the half-way face); solid
  cells, Guo body forcing, single or double precision, NumPy access to density, velocity,
  pressure and populations, and VTK ImageData (.vti) output.
* ``UnitConverter`` -- conversion between SI units and lattice units, with stability and Mach
  number advice.
* ``ConfigError`` (a ``ValueError``) for bad parameters and inputs, and ``InstabilityError``
  (a ``RuntimeError``) for runs that blow up.
* ``set_num_threads`` / ``num_threads`` for the OpenMP sweeps, and the D3Q19 descriptor:
  ``weights()``, ``velocities()``, ``opposite()`` and ``cs2`` (the squared lattice speed of
  sound, 1/3).

NumPy arrays are indexed ``[x, y, z]``.

Inside YADE the package adds the engines ``LBMEngine`` (the fluid coupled to YADE's spheres;
its parameters are parsed and checked by ``yadelbm.engine_settings``, which needs no YADE),
``DetachmentRecorder`` (``yadelbm.analyzers``) and ``CheckpointEngine``
(``yadelbm.checkpoint``).

Example::

    import numpy as np
    import yadelbm

    lat = yadelbm.Lattice((32, 32, 1), tau=0.8)
    lat.step(100)
    print(lat.diagnostics())
"""

__version__ = "0.1.0"

_HINT = (
    "Build the extension with `make build` (it lands in build/python/yadelbm; put build/python "
    "on PYTHONPATH), and run it with the interpreter it was built for, /usr/bin/python3 "
    "(Debian's, with numpy) or yade -- not another python3 found first on PATH."
)

try:
    import numpy as _numpy  # every array the core returns is a NumPy array
except ImportError as _error:  # pragma: no cover - depends on the interpreter
    import sys as _sys

    raise ImportError(
        f"yadelbm needs numpy, which this interpreter ({_sys.executable}) cannot import "
        f"({_error}). {_HINT}"
    ) from _error
del _numpy

try:
    from ._core import (
        ConfigError,
        InstabilityError,
        Lattice,
        UnitConverter,
        cs2,
        num_threads,
        opposite,
        set_num_threads,
        velocities,
        weights,
    )
except ImportError as _error:  # pragma: no cover - depends on the build
    import sys as _sys

    raise ImportError(
        "yadelbm: the compiled extension yadelbm._core could not be imported "
        f"({_error}). {_HINT} This interpreter is {_sys.executable} (Python "
        f"{_sys.version_info.major}.{_sys.version_info.minor})."
    ) from _error

__all__ = [
    "ConfigError",
    "InstabilityError",
    "Lattice",
    "UnitConverter",
    "cs2",
    "num_threads",
    "opposite",
    "set_num_threads",
    "velocities",
    "weights",
    "__version__",
]


def __getattr__(name):
    """``yadelbm.LBMEngine`` and ``yadelbm.DetachmentRecorder`` are built on YADE's PyRunner
    when first asked for (inside YADE)."""
    if name == "LBMEngine":
        from . import engine

        return engine.LBMEngine
    if name == "DetachmentRecorder":
        from . import analyzers

        return analyzers.DetachmentRecorder
    if name == "CheckpointEngine":
        from . import checkpoint

        return checkpoint.CheckpointEngine
    raise AttributeError(f"module 'yadelbm' has no attribute {name!r}")
