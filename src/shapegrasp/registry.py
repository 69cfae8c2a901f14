"""Name registries: hand models, soft objects, hand drivers and camera sources.

Each kind of pluggable thing keeps a :class:`Registry`; implementations
register with its decorator, which refuses duplicate names, and callers get
them back by name, with an error listing the names allowed.

>>> shapes = Registry("shape")
>>> @shapes.register("square")
... def square():
...     return 4
>>> shapes.names(), shapes.get("square")()
(['square'], 4)
>>> shapes.get("circle")
Traceback (most recent call last):
...
shapegrasp.errors.InvalidInput: 'circle' is not a valid shape, must be one of 'square'
"""

from .errors import InvalidInput

__all__ = ["Registry"]


class Registry:
    """Things of one `kind`, by name."""

    def __init__(self, kind, attribute=None):
        self.kind = kind
        self.attribute = attribute  # set on a registered class: its registered name
        self._items = {}

    def register(self, name):
        """Decorator registering a class or function as `name`."""

        def decorator(item):
            if name in self._items:
                raise ValueError(f"a {self.kind} named '{name}' is already registered")
            if self.attribute is not None:
                setattr(item, self.attribute, name)
            self._items[name] = item
            return item

        return decorator

    def names(self):
        return sorted(self._items)

    def __contains__(self, name):
        return name in self._items

    def get(self, name, hint=""):
        try:
            return self._items[name]
        except (KeyError, TypeError):
            allowed = ", ".join(f"'{n}'" for n in self.names())
            raise InvalidInput(f"{name!r} is not a valid {self.kind}, must be one of {allowed}{hint}") from None
