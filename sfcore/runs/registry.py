"""One registry pattern for the kinds a config can name: planners (``[motions.NAME] kind``),
controllers (``[controller] kind``) and noise models (``[noise] kind``).

Each kind is one entry (a `Kind`): its name, its options (a frozen dataclass whose fields are
the keys it takes, declared once with `sfcore.runs.schema.key`) and the answers the rest of the
wing asks of it, so that no module names kinds. The config's schema, its checks and the docs'
tables are derived from the entries. Adding a kind is one file and one `register` line::

    register(ControllerKind("hold", build_hold, HoldOptions, doc="..."))

`register` puts an entry in its family's `Registry` (`sfcore.runs.planners.PLANNERS`,
`sfcore.runs.controllers.CONTROLLERS`, `sfcore.runs.noises.NOISES`); a config names it by its
``kind`` from then on, ``sfcore run`` included (a config's ``plugins`` imports the files that
register a user's own kinds).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar, Generic, TypeVar

from .schema import Key, schema_of


class Kind:
    """One registered kind (a mixin of each family's frozen entry dataclass): its name in
    configs, its options and one line for the docs.

    Attributes:
        kind: Its name (``kind = "..."`` in a config).
        options: Its options class: the keys it takes, as fields declared with `key`.
        doc: One line for the docs and the config's schema.
    """

    kind: str
    options: type
    doc: str
    #: ``options -> message or None``: a rule between the kind's keys that no one key's check can
    #: hold (a family whose entries have none leaves it None).
    check: Callable[[Any], str | None] | None = None
    #: The family's options base class; an entry's options must subclass it.
    base: ClassVar[type]

    @property
    def schema(self) -> dict[str, Key]:
        """Its keys as `sfcore.runs.schema.Key` (``kind`` included)."""
        return schema_of(self.options)

    @property
    def keys(self) -> frozenset[str]:
        """The keys it takes (besides ``kind``)."""
        return frozenset(self.schema) - {"kind"}

    def check_entry(self) -> None:
        """Refuse, with a TypeError, an entry whose answers contradict its options (a hook)."""


E = TypeVar("E", bound=Kind)


class Registry(dict[str, E], Generic[E]):
    """The registered kinds of one family, by name, in the order they were registered.

    A dict (``REGISTRY[kind]``, ``kind in REGISTRY``, ``list(REGISTRY)``) with `register`, which
    checks an entry before it accepts it, and `schema`, the union of the kinds' keys.
    """

    def __init__(self, family: str, entry: type[E], one_default: bool = True):
        super().__init__()
        self.family = family
        self.entry = entry
        #: A key defaults the same in every kind (a table is then read against the union of keys).
        self.one_default = one_default

    def register(self, entry: E) -> E:
        """Add an entry (or replace the one of the same kind); returns it.

        Raises:
            TypeError: Not an entry of this family, or options that do not subclass the
                family's base, or answers that contradict the options (`Kind.check_entry`).
            ValueError: A key whose default differs from another kind's.
        """
        if not isinstance(entry, self.entry):
            raise TypeError(f"the {self.family} registry takes a {self.entry.__module__}.{self.entry.__name__}, "
                            f"got {type(entry).__name__}")
        options = entry.options
        if not (isinstance(options, type) and issubclass(options, self.entry.base)):
            raise TypeError(f"{self.family} {entry.kind!r}: options must be a subclass of "
                            f"{self.entry.base.__module__}.{self.entry.base.__name__}")
        for name, spec in entry.schema.items() if self.one_default else ():  # one key, one default
            for other in self.values():
                theirs = other.schema.get(name)
                if other.kind != entry.kind and theirs is not None and theirs.default != spec.default:
                    raise ValueError(f"{self.family} {entry.kind!r}: key {name!r} defaults to "
                                    f"{spec.default!r}, but {other.kind!r} gives it "
                                    f"{theirs.default!r}; use another name")
        entry.check_entry()
        self[entry.kind] = entry
        return entry

    def unregister(self, kind: str) -> None:
        """Remove a kind (tests add toy ones)."""
        self.pop(kind, None)

    def schema(self) -> dict[str, Key]:
        """Every key this family's table may hold: ``kind`` and the keys of the registered kinds."""
        union: dict[str, Key] = {}
        for entry in self.values():
            union.update({name: spec for name, spec in entry.schema.items() if name not in union})
        return union or schema_of(self.entry.base)

    def kind_check(self, x: Any) -> str | None:
        """The check of a ``kind`` key: one of the registered kinds."""
        return None if x in self else f"must be one of {list(self)}"


#: The registries by entry class, filled by the families' modules (`register` dispatches on it).
_FAMILIES: dict[type, Registry[Any]] = {}


def family(registry: Registry[E]) -> Registry[E]:
    """Make ``registry`` the one `register` puts its entry class's entries in; returns it."""
    _FAMILIES[registry.entry] = registry
    return registry


def register(entry: E) -> E:
    """Register a planner (`sfcore.runs.planners.Planner`), a controller
    (`sfcore.runs.controllers.ControllerKind`) or a noise model (`sfcore.runs.noises.NoiseKind`)
    in its family's registry; returns it.

    Raises:
        TypeError: Not an entry of any family, or one its registry refuses.
    """
    for cls, registry in _FAMILIES.items():
        if isinstance(entry, cls):
            return registry.register(entry)
    raise TypeError(f"register takes a sfcore.runs.planners.Planner, sfcore.runs.controllers.ControllerKind or "
                    f"sfcore.runs.noises.NoiseKind, got {type(entry).__name__}")
