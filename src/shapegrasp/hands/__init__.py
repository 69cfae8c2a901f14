"""Hand models, registered by name.

A hand model knows its finger names and which finger placements it can
reach; the selection code asks it for grasps and never names a hand itself.
``load("barrett")`` is the one way in::

    >>> from shapegrasp import hands
    >>> hand = hands.load("barrett")
    >>> hand.finger_names
    ('F1', 'F2', 'F3')
    >>> "barrett" in hands.names()
    True

New hands subclass :class:`HandModel` and register with
:func:`register`, which refuses duplicate names.
"""

from ..errors import InvalidInput
from .base import GraspSet, HandModel

__all__ = ["GraspSet", "HandModel", "register", "load", "names"]

_REGISTRY = {}


def register(name):
    """Class decorator registering a :class:`HandModel` subclass as `name`."""

    def decorator(cls):
        if name in _REGISTRY:
            raise ValueError(f"a hand named '{name}' is already registered")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return decorator


def names():
    """Registered hand names, sorted."""
    return sorted(_REGISTRY)


def load(name, **params):
    """Instantiate the hand model registered as `name`.

    Parameters
    ----------
    name : str or HandModel
        A registered name; a model instance is returned as it is.
    **params
        Passed to the model's constructor.
    """
    if isinstance(name, HandModel):
        return name
    try:
        cls = _REGISTRY[name]
    except (KeyError, TypeError):
        allowed = ", ".join(f"'{n}'" for n in names())
        raise InvalidInput(f"{name!r} is not a valid hand, must be one of {allowed}") from None
    return cls(**params)


from . import barrett  # noqa: E402,F401  (registers the built-in hands)
