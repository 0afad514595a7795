"""Reusable parts of the suffusion scenes (doc/scenes_api.md).

  cases     Table 1's cases, Table 2's parameters, the scales "tiny", "quick", "paper"
            (pure data: imports outside YADE)
  cli       a scene script's parameters: --help, key=value, readParamsFromTable
  dem       DEM engine list, rolling stiffness, wall stresses, box bounds, porosity, run_until
  sample    binary sample preparation (cloud, radius expansion, isotropic consolidation, the
            stress path to sigma_v), save and reuse of prepared samples
  walls     permeable walls through YADE's interaction masks
  erosion   the suffusion stage: permeable walls, tracker, release, seepage flow, detachment
            analyzers, the run and its eroded-mass history
  outputs   eroded.csv, eroded_grains.csv, eroded.png, VTK particles, JSON
  ErosionTracker   (engine, tracker.py) records the fines leaving the sample and erases them
  CyclicLoad       (engine, loading.py) sine stress goal for the top wall

The modules other than cases and cli import YADE when their functions run; the engines are built
on YADE's PyRunner on first access (yadelbm.scenes.ErosionTracker inside YADE).
"""
from . import cases, cli  # noqa: F401

_ENGINES = {"ErosionTracker": "tracker", "CyclicLoad": "loading"}
_MODULES = ("dem", "sample", "walls", "erosion", "outputs", "tracker", "loading")

__all__ = ["cases", "cli", *_MODULES]  # the engines (inside YADE only) are left out of import *


def __getattr__(name):
    import importlib
    if name in _ENGINES:
        return getattr(importlib.import_module(f".{_ENGINES[name]}", __name__), name)
    if name in _MODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
