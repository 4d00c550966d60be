"""Names of a package imported on their first use (PEP 562), for ``navreach`` and
``navreach.geometry``: the one ``__getattr__`` and ``__dir__`` pair both packages use.

A package lists where each of its public names lives; the module is imported when the
name is first read, and the name is then kept in the package's namespace, so that
importing the package costs nothing until a name is used (``navreach --version`` and
``navreach validate`` start without cdd, h5py or scipy).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_exports(package: str, exports: dict[str, str], namespace: dict[str, Any], public: list[str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of *package*, whose name ``N`` lives in its
    submodule ``exports[N]``; *namespace* is the package's ``globals()``, *public* its
    ``__all__``.

    >>> space = {}
    >>> get, names = lazy_exports("navreach", {"MAX_STEPS": "limits"}, space, ["MAX_STEPS"])
    >>> get("MAX_STEPS") > 0, "MAX_STEPS" in space, names()
    (True, True, ['MAX_STEPS'])
    """

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(public))

    return __getattr__, __dir__
