"""The record of a run: what it was set up with, typed and versioned.

One :class:`RunRecord` serves the simulated run (:mod:`shapegrasp.experiment`),
the run at the robot (:mod:`shapegrasp.robot`), the run log (its
``/shapegrasp/setup`` message holds :meth:`RunRecord.to_dict` as JSON) and
replay (:meth:`RunRecord.from_dict`). The per-frame values are
:class:`shapegrasp.shaping.LogRow`.
"""

from dataclasses import asdict, dataclass, field, fields

from .errors import InvalidInput

__all__ = ["RunRecord", "RUN_RECORD_VERSION"]

RUN_RECORD_VERSION = 2


@dataclass(frozen=True)
class RunRecord:
    """How a run was set up.

    Attributes
    ----------
    object : dict
        The object: ``name`` and, in simulation, its material.
    target : str
        The target spec, ``"setup file"`` or ``"contour"``.
    seed : int or None
        The simulation's seed (None at the robot).
    backend : str
        ``"mujoco"``, ``"fake"``, ``"robot"`` or ``"emulator"``.
    hand, method, controller : str
    config : dict
        The hand configuration the run used (Barrett: ``yaw_deg``,
        ``spread_deg``).
    alignment : dict
        How the configuration was found (``method``, and the misses of a
        paper grasp's contacts on the real lines, ``miss_mm``).
    px_per_mm : float or None
    palm_center_px : list of float
    settings : dict
        ``loop`` (the LoopConfig) and the scene's or camera's settings.
    selection : dict
        What :func:`shapegrasp.select_grasp` was given (replay selects again).
    center : list of float
    initial_contour, desired_contour : list of [x, y]
    version : int
    """

    object: dict
    target: str
    seed: object
    backend: str
    hand: str
    method: str
    controller: str
    config: dict
    alignment: dict
    px_per_mm: object
    palm_center_px: list
    settings: dict
    selection: dict
    center: list
    initial_contour: list = field(repr=False)
    desired_contour: list = field(repr=False)
    version: int = RUN_RECORD_VERSION

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data, source="run record"):
        """A record read back (a log's setup message); its version must be this one."""
        if not isinstance(data, dict) or data.get("version") != RUN_RECORD_VERSION:
            found = data.get("version") if isinstance(data, dict) else None
            raise InvalidInput(f"{source} has version {found!r}, this shapegrasp reads version {RUN_RECORD_VERSION}")
        names = {f.name for f in fields(cls)}
        missing = sorted(names - set(data) - {"version"})
        if missing:
            raise InvalidInput(f"{source} lacks field(s) {', '.join(missing)}")
        return cls(**{k: v for k, v in data.items() if k in names})
