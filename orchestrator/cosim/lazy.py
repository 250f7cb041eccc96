"""Public names of a package imported on first use (PEP 562), so that a command line that
needs few of them starts without importing the rest (fmpy, matplotlib, Dask, the SDK)."""

from __future__ import annotations

from importlib import import_module


def lazy_names(package: str, where: dict, namespace: dict):
    """The ``__getattr__`` and ``__dir__`` of ``package`` whose names ``where`` maps to the
    (relative) modules defining them; ``namespace`` is the package's ``globals()``, where a name
    is kept once imported."""

    def __getattr__(name: str):
        if name in where:
            value = getattr(import_module(where[name], package), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(namespace.get("__all__", ())))

    return __getattr__, __dir__
