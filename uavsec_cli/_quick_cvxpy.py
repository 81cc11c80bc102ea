"""Import cvxpy without scipy.stats, which it loads for one function we never call.

cvxpy's ``atoms.quantum_rel_entr`` does ``from scipy.stats import entropy``
at import time, and importing scipy.stats (hundreds of docstrings parsed)
was the largest single part of importing the controller: about a second of
the ~3 s before a worker can start its first case, measured here with
``python -X importtime``. While cvxpy itself is being imported, a stand-in
``scipy.stats`` offers ``entropy`` as a thin function that imports the real
one when first called; the stand-in is removed once cvxpy is in, so
``import scipy.stats`` anywhere afterwards gets the real module.

:func:`install` (run by ``import uavsec_cli``) puts a finder in front of the
first import of ``cvxpy`` that does this; it imports nothing itself. Where
scipy.stats is already imported, or the stand-in is not enough (another
module asks for more of scipy.stats), cvxpy is imported the ordinary way.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
import types

TARGET = "cvxpy"
STATS = "scipy.stats"


def entropy(*args, **kwargs):
    """scipy.stats.entropy, imported on first use."""
    from scipy.stats import entropy as real

    return real(*args, **kwargs)


def _stand_in() -> types.ModuleType:
    module = types.ModuleType(
        STATS, "stand-in for scipy.stats while cvxpy is imported (uavsec_cli._quick_cvxpy)"
    )
    module.entropy = entropy
    return module


def _remove(stand_in: types.ModuleType) -> None:
    if sys.modules.get(STATS) is stand_in:
        del sys.modules[STATS]
    scipy = sys.modules.get("scipy")
    if scipy is not None and vars(scipy).get("stats") is stand_in:
        delattr(scipy, "stats")


class _Loader(importlib.abc.Loader):
    """Runs cvxpy's own loader with the stand-in in place."""

    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module) -> None:
        if STATS in sys.modules:  # already imported: nothing to save
            self.loader.exec_module(module)
            return
        stand_in = _stand_in()
        sys.modules[STATS] = stand_in
        try:
            self.loader.exec_module(module)
        except ImportError as err:
            if not _about_stats(err):
                raise
            _remove(stand_in)
            _forget_partial_cvxpy()
            sys.modules[TARGET] = module
            self.loader.exec_module(module)  # the ordinary way
        finally:
            _remove(stand_in)


def _about_stats(err: ImportError) -> bool:
    return (err.name or "").startswith(STATS) or STATS in str(err)


def _forget_partial_cvxpy() -> None:
    for name in [n for n in sys.modules if n.startswith(TARGET + ".")]:
        del sys.modules[name]


class _Finder(importlib.abc.MetaPathFinder):
    """Finds ``cvxpy`` as the other finders do, and wraps its loader; once."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != TARGET:
            return None
        uninstall()  # one shot: from here on the ordinary machinery
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or spec.loader is None:
            return None
        spec.loader = _Loader(spec.loader)
        return spec


_FINDER = _Finder()


def install() -> None:
    """Wrap the first import of cvxpy (nothing happens if it is already imported)."""
    if TARGET not in sys.modules and _FINDER not in sys.meta_path:
        sys.meta_path.insert(0, _FINDER)


def uninstall() -> None:
    if _FINDER in sys.meta_path:
        sys.meta_path.remove(_FINDER)
