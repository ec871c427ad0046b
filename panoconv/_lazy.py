"""Attributes of a package imported on first use (PEP 562), so that a command
imports only the path it runs (start-up counts on a farm)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_attributes(package: str, names: Mapping[str, str], namespace: dict[str, Any]
                    ) -> Callable[[str], Any]:
    """A module ``__getattr__``: ``names`` maps an attribute to its submodule of
    ``package``; the value is imported once and kept in ``namespace``."""

    def __getattr__(name: str) -> Any:
        if name in names:
            value = getattr(importlib.import_module(f".{names[name]}", package), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
