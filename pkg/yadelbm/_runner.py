"""The one registry of the package's YADE engines.

YADE runs a ``PyRunner`` by evaluating its ``command`` string. The package's engines
(``LBMEngine``, ``DetachmentRecorder``, ``CheckpointEngine``, the scenes' engines) are Python
subclasses of ``PyRunner``; each registers itself here and gets a command that calls its
``_run()`` method. ``yade()`` gives the YADE module, with a message that says how to run
inside YADE when it is not there.
"""
import itertools
import sys

_LIVE = {}
_KEYS = itertools.count(1)


def yade(what="this engine"):
    """The ``yade`` module; ImportError naming `what` outside YADE."""
    if "yade" not in sys.modules:
        try:
            import yade  # noqa: F401
        except ImportError as e:  # pragma: no cover - only outside YADE
            raise ImportError(f"{what} runs inside YADE: start the script with `yade -n -x script.py`") from e
    return sys.modules["yade"]


def register(engine):
    """Registers `engine` (a PyRunner subclass with a ``_run()`` method) and sets its command.
    Returns its key."""
    key = next(_KEYS)
    _LIVE[key] = engine
    engine._key = key
    engine.command = f"__import__('yadelbm._runner')._runner.run({key})"
    return key


def unregister(engine):
    """Forgets `engine` (its command then does nothing)."""
    _LIVE.pop(getattr(engine, "_key", None), None)


def run(key):
    """Called by a registered engine's command every iterPeriod DEM steps."""
    engine = _LIVE.get(key)
    if engine is not None:
        engine._run()


def engines(kind=None):
    """The registered engines, oldest first (only those of class `kind` if given)."""
    return [e for _, e in sorted(_LIVE.items()) if kind is None or isinstance(e, kind)]
