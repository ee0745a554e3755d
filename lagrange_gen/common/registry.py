"""The one registry helper: named entries, registered by a decorator, found by name, discovered per module.

The package's extension points (force laws and stateful components in
:mod:`lagrange_gen.components`, effect kinds in :mod:`lagrange_gen.identify.effects`, evaluators in
:mod:`lagrange_gen.runtime.evaluators`) each keep one :class:`Registry`.  An entry is added by
decorating its class with :meth:`Registry.register` (or, for a module that names its entry by an
attribute, by :meth:`Registry.discover` with ``attribute=``); every module of the package is imported
by :meth:`Registry.discover` (:mod:`pkgutil`), so adding an entry is adding one module.  One rule
for every registry:

* a name is taken once: a second, different entry under it is refused, naming both;
* an unknown name is refused naming the registry, the names it holds and the closest one
  (``unknown force law 'herz'; available: ..., hertz, ... (did you mean 'hertz'?)``);
* the registry reads like a mapping ``{name: entry}`` in its own order (registration order, or
  the ``order`` key it was made with).
"""
from __future__ import annotations

import contextlib

import importlib
import pkgutil
from collections.abc import Mapping
from types import ModuleType
from typing import Any, Callable, Generic, Iterable, Iterator, TypeVar

from lagrange_gen.common.csvio import close_match
from lagrange_gen.common.errors import ModelError

__all__ = ["Registry", "import_modules"]

T = TypeVar("T")
_MISSING = object()


def import_modules(package: str, path: Iterable[str], skip: Iterable[str] = ()) -> list[ModuleType]:
    """Import every module of the package ``package`` found on ``path`` (its ``__path__``).

    Modules whose name starts with ``_`` and those named in ``skip`` are left out; the others are
    imported in sorted order, so that registration order does not depend on the file system.

    Returns
    -------
    list of module
        The imported modules, in that order.
    """
    skip = set(skip)
    names = sorted({m.name for m in pkgutil.iter_modules(list(path))})
    return [importlib.import_module(f"{package}.{n}") for n in names if not n.startswith("_") and n not in skip]


class Registry(Mapping, Generic[T]):
    """Named entries of one kind: ``{name: entry}``, filled by :meth:`register` and :meth:`discover`.

    Parameters
    ----------
    what : str
        What an entry is, for the messages (``"force law"``, ``"effect kind"``, ``"evaluator"``).
    error : exception class
        Raised on a bad registration (default :class:`~lagrange_gen.common.errors.ModelError`).
    unknown : exception class, optional
        Raised by :meth:`get` for an unknown name (default: ``error``).
    name_of : callable, optional
        ``name_of(obj)`` gives the name an object registers under (default: its ``name``
        attribute).
    check : callable, optional
        ``check(obj)`` refuses a bad object (raising ``error``) before it is added.
    make : callable, optional
        ``make(obj)`` gives the stored entry (default: the object itself, e.g. an effect kind's
        registry stores an instance of the decorated class).
    order : callable, optional
        ``order(name, entry)`` is the sort key the registry is kept in; default: registration order.
    identifier : bool
        Require names that are lower-case Python identifiers.
    exclusive : sequence of Registry
        Other registries whose names this one may not take (one namespace for two kinds).
    """

    def __init__(self, what: str, *, error: type[Exception] = ModelError, unknown: type[Exception] | None = None,
                 name_of: Callable[[Any], str] | None = None, check: Callable[[Any], None] | None = None,
                 make: Callable[[Any], T] | None = None, order: Callable[[str, T], Any] | None = None,
                 identifier: bool = False, exclusive: Iterable["Registry"] = ()) -> None:
        self.what = what
        self.error = error
        self.unknown = unknown or error
        self._name_of = name_of or (lambda obj: getattr(obj, "name", None))
        self._check = check
        self._make = make
        self._order = order
        self._identifier = identifier
        self._exclusive = tuple(exclusive)
        self._entries: dict[str, T] = {}
        self._sources: dict[str, Any] = {}

    # ------------------------------------------------------------------ filling
    def register(self, obj: Any = None, *, name: str | None = None):
        """Add ``obj`` under ``name`` (default: its name); usable as ``@registry.register``.

        Registering the same object again under the same name does nothing (a module imported
        twice by discovery).

        Returns
        -------
        object
            ``obj`` itself (so the decorated class stays what it was), or, called with only
            ``name=``, a decorator.

        Raises
        ------
        error
            If the name is not a string (or not a lower-case identifier, for a registry that asks
            for one), is taken by another entry here or in an exclusive registry, or ``check``
            refuses the object.
        """
        if obj is None:
            return lambda o: self.register(o, name=name)
        key = self._name_of(obj) if name is None else name
        label = getattr(obj, "__name__", repr(obj))
        if not isinstance(key, str) or not key:
            raise self.error(f"{self.what} {label}: its name must be a non-empty string, got {key!r}")
        if self._identifier and not (key.isidentifier() and key == key.lower()):
            raise self.error(f"{self.what} {label}: 'name' must be a lower-case identifier, got {key!r}")
        if key in self._sources:
            if self._sources[key] is obj:
                return obj
            old = getattr(self._sources[key], "__name__", repr(self._sources[key]))
            raise self.error(f"{self.what} name {key!r} is used twice ({old}, {label})")
        for other in self._exclusive:
            if key in other:
                raise self.error(f"{self.what} name {key!r} is already used by the {other.what} "
                                 f"{getattr(other._sources.get(key), '__name__', key)}")
        if self._check is not None:
            self._check(obj)
        entry = self._make(obj) if self._make is not None else obj
        self._entries[key] = entry
        self._sources[key] = obj
        if self._order is not None:
            self._entries = dict(sorted(self._entries.items(), key=lambda kv: self._order(*kv)))
        return obj

    def discover(self, package: str, path: Iterable[str], *, skip: Iterable[str] = (),
                 attribute: str | None = None) -> list[ModuleType]:
        """Import every module of ``package`` (:func:`import_modules`); their decorators register.

        With ``attribute``, a module that defines it registers its value under the module's name
        (``EVALUATOR = NumpyEvaluator`` in ``numpy_eval.py`` is the evaluator ``numpy_eval``).

        Returns
        -------
        list of module
            The modules imported.
        """
        mods = import_modules(package, path, skip)
        if attribute is not None:
            for mod in mods:
                entry = getattr(mod, attribute, None)
                if entry is not None:
                    self.register(entry, name=mod.__name__.rsplit(".", 1)[-1])
        return mods

    def pop(self, name: str, default: Any = _MISSING) -> Any:
        """Remove the entry ``name`` and return it (``default`` if there is none; else the error)."""
        if name not in self._entries:
            if default is _MISSING:
                self.get(name)
            return default
        self._sources.pop(name, None)
        return self._entries.pop(name)

    @contextlib.contextmanager
    def without(self, names: Iterable[str]) -> Iterator["Registry"]:
        """The registry with the entries ``names`` hidden for the duration of a ``with`` block.

        For a check of how the library's size changes a result (a smaller library); the entries
        and their order are put back exactly on leaving, also on an exception.
        """
        saved = dict(self._entries), dict(self._sources)
        for name in names:
            self._entries.pop(name, None)
            self._sources.pop(name, None)
        try:
            yield self
        finally:
            self._entries, self._sources = saved

    # ------------------------------------------------------------------ reading
    def get(self, name: str, default: Any = _MISSING) -> T:
        """The entry registered as ``name``; ``default`` if given and there is none.

        Raises
        ------
        unknown
            For an unknown name (and no ``default``): ``unknown <what> <name>; available: ...``,
            with the closest registered name when there is one.
        """
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            if default is not _MISSING:
                return default
        guess = close_match(name, self._entries, cutoff=0.6) if isinstance(name, str) else None
        hint = f" (did you mean {guess!r}?)" if guess else ""
        raise self.unknown(f"unknown {self.what} {name!r}; available: {', '.join(self.names()) or 'none'}{hint}")

    def names(self) -> tuple[str, ...]:
        """The registered names, in the registry's order."""
        return tuple(self._entries)

    def __getitem__(self, name: str) -> T:
        return self._entries[name]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.what!r}: {', '.join(self._entries)})"
