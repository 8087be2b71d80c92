"""Frozen records that are cheap to make.

A frozen dataclass's generated ``__init__`` sets each field with ``object.__setattr__`` (~0.2 us
a field on this project's machine): the rich path (:func:`fivelink.run_posture`) makes a
problem of 20 fields, a solution, three reactions and an outcome per call, ~60 such calls.
:func:`fast_init` gives a frozen dataclass an ``__init__`` with the same signature, defaults,
default factories and ``__post_init__`` call that fills the instance's ``__dict__`` in one
update; everything else (frozen attributes, ``repr``, ``eq``, ``replace``, pickling) stays the
dataclass's. Applied on top of ``@dataclass(frozen=True)``::

    @fast_init
    @dataclass(frozen=True)
    class Record: ...
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any, TypeVar

T = TypeVar("T")

_MISSING = dataclasses.MISSING


class _Factory:
    """The default of a field made by its factory (shown as dataclasses shows it)."""

    def __repr__(self) -> str:
        return "<factory>"


_UNSET = _Factory()


def fast_init(cls: type[T]) -> type[T]:
    """``cls`` (a frozen dataclass without slots, ``InitVar`` or ``init=False`` fields) with an
    ``__init__`` that sets every field in one ``__dict__`` update."""
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen or not params.init:
        raise TypeError(f"fast_init takes a frozen dataclass with its own __init__, not {cls!r}")
    if "__slots__" in cls.__dict__:
        raise TypeError(f"fast_init: {cls.__name__} has slots (no instance __dict__ to fill)")
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    given = list(inspect.signature(cls.__init__).parameters.values())[1:]  # the dataclass's
    if [p.name for p in given] != [f.name for f in fields] or any(
        p.kind is not p.POSITIONAL_OR_KEYWORD for p in given
    ):
        raise TypeError(
            f"fast_init: {cls.__name__}'s __init__ is not its fields in order, positional or "
            "keyword (InitVar, init=False or keyword-only fields)"
        )
    namespace: dict[str, object] = {"_UNSET": _UNSET}
    args, items = [], []
    for f in fields:
        if f.default is not _MISSING:
            namespace[f"_default_{f.name}"] = f.default
            args.append(f"{f.name}=_default_{f.name}")
            items.append(f"{f.name!r}: {f.name}")
        elif f.default_factory is not _MISSING:
            namespace[f"_factory_{f.name}"] = f.default_factory
            args.append(f"{f.name}=_UNSET")
            items.append(f"{f.name!r}: _factory_{f.name}() if {f.name} is _UNSET else {f.name}")
        else:
            args.append(f.name)
            items.append(f"{f.name!r}: {f.name}")
    post = "\n    self.__post_init__()" if hasattr(cls, "__post_init__") else ""
    source = (
        f"def __init__(self, {', '.join(args)}):\n"
        f"    self.__dict__.update({{{', '.join(items)}}}){post}\n"
    )
    exec(source, namespace)  # noqa: S102 (generated from the field names, as dataclasses does)
    init: Any = namespace["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__annotations__ = dict(cls.__init__.__annotations__)
    type.__setattr__(cls, "__init__", init)
    return cls


__all__ = ["fast_init"]
