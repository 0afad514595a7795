"""The YADE engine classes (LBMEngine, DetachmentRecorder, CheckpointEngine) derive from YADE's
PyRunner, so they can only be built inside YADE: each module builds its class on first access."""


def class_getattr(module, name, factory):
    """A module __getattr__ that builds `name` with factory() on first access and caches it."""
    cache = {}

    def __getattr__(attr):
        if attr == name:
            if name not in cache:
                cache[name] = factory()
            return cache[name]
        raise AttributeError(f"module {module!r} has no attribute {attr!r}")

    return __getattr__
