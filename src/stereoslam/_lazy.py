"""Lazy re-exports for package ``__init__`` files (the scikit-image / SPEC 1 pattern).

A package lists its public names and the submodule each lives in; nothing is imported until a
name is first used, so ``import stereoslam`` stays cheap and numba compiles nothing at import.
``dir()`` and tab completion still show every public name.

Example
-------
In ``stereoslam/slam/fastslam/__init__.py``::

    from stereoslam._lazy import attach
    __getattr__, __dir__, __all__ = attach(__name__, {"filter": ["FastSLAM", "FastSLAMConfig"]})
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping


def attach(package: str, exports: Mapping[str, Iterable[str]], submodules: Iterable[str] = ()
           ) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str]]:
    """Module-level ``__getattr__``, ``__dir__`` and ``__all__`` for lazy re-exports.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping of str to iterable of str
        Submodule name (relative, e.g. ``"filter"``, or absolute ``"stereoslam.geometry.trajectory"``)
        to the public names it defines.
    submodules : iterable of str
        Subpackages or modules reachable as attributes (``stereoslam.stereo``), imported on first
        use.

    Returns
    -------
    __getattr__, __dir__, __all__
    """
    where: dict[str, str] = {}
    for module, names in exports.items():
        target = module if module.startswith("stereoslam.") else f"{package}.{module}"
        for name in names:
            if name in where:
                raise RuntimeError(f"{package}: {name!r} is exported twice")  # a packaging bug
            where[name] = target
    subs = list(submodules)
    public = sorted(where) + sorted(subs)

    def __getattr__(name: str):
        if name in where:
            return getattr(importlib.import_module(where[name]), name)
        if name in subs:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return list(public)

    return __getattr__, __dir__, list(public)
