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

from ..registry import Registry
from .base import GraspSet, HandModel, Pad

__all__ = ["GraspSet", "HandModel", "Pad", "register", "load", "names"]

_HANDS = Registry("hand", attribute="name")
register = _HANDS.register
names = _HANDS.names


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
    return _HANDS.get(name)(**params)


from . import barrett, parallel_jaw  # noqa: E402,F401  (registers the built-in hands)
