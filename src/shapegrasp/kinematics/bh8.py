"""Top-view kinematics of the Barrett BH8-series hand (BH-262).

Numbers are the published BH8-series geometry (sources in
``docs/bh262_model.md``); ``bh262.xml`` builds the simulated hand from the
same values.

Seen from above along the palm normal (world frame: x, y in metres, z up,
angles counter-clockwise), F3 points along the hand's ``yaw`` and moves on
the line through the palm centre; F1 and F2 turn about spread pivots
``PIVOT_OFFSET`` either side of the palm centre (perpendicular to F3) and
move on lines through their pivots at ``yaw -+ phi``, with
``phi = pi - spread``. So F1's and F2's lines miss the palm centre by
``PIVOT_OFFSET * |cos phi|``.

Along its line each finger's inner contact surface sits at a distance ``s``
from its anchor (the palm centre for F3, the pivot for F1/F2): ``s`` is
``TRAVEL[1]`` with the finger open (knuckle 50 mm out, the fingertip's
10 mm radius inside that) and falls as the finger closes.
"""

import numpy as np

from ..errors import InvalidInput

__all__ = [
    "PIVOT_OFFSET", "PALM_OFFSET", "PROXIMAL_LENGTH", "DISTAL_LENGTH", "PROXIMAL_RANGE_DEG",
    "DISTAL_COUPLING", "TIP_RADIUS", "TRAVEL", "SPREAD_RANGE_DEG", "finger_lines", "align",
]

PIVOT_OFFSET = 0.025  # (m) spread axes from the palm centre
PALM_OFFSET = 0.050  # (m) knuckle link, from the palm centre (F3) or the pivot (F1, F2)
PROXIMAL_LENGTH = 0.070  # (m)
DISTAL_LENGTH = 0.055  # (m)
PROXIMAL_RANGE_DEG = (0.0, 140.0)
DISTAL_COUPLING = 1.0 / 3.0  # distal angle per proximal angle
TIP_RADIUS = 0.010  # (m) fingertip capsule
TRAVEL = (0.005, PALM_OFFSET - TIP_RADIUS)  # (m) contact surface from the anchor: closed .. open
SPREAD_RANGE_DEG = (0.0, 180.0)
FINGERS = ("F1", "F2", "F3")


def finger_lines(yaw, phi):
    """Each finger's path in the top view, world frame.

    Parameters
    ----------
    yaw : float
        Hand rotation about the palm normal (rad, counter-clockwise seen
        from above); F3 points along ``yaw``.
    phi : float
        Angle from F3 to F1 and F2 (rad); the spread joint is ``pi - phi``.

    Returns
    -------
    dict of name to (point, direction)
        The anchor (m) and the outward unit direction; the finger closes
        along ``-direction``.

    Examples
    --------
    >>> lines = finger_lines(0.0, np.pi / 2)
    >>> [np.round(lines[f][0], 3).tolist() for f in ("F1", "F2", "F3")]
    [[0.0, -0.025], [0.0, 0.025], [0.0, 0.0]]
    """
    c, s = np.cos(yaw), np.sin(yaw)

    def rot(x, y):
        return np.array([c * x - s * y, s * x + c * y])

    return {
        "F1": (rot(0.0, -PIVOT_OFFSET), np.array([np.cos(yaw - phi), np.sin(yaw - phi)])),
        "F2": (rot(0.0, PIVOT_OFFSET), np.array([np.cos(yaw + phi), np.sin(yaw + phi)])),
        "F3": (np.zeros(2), np.array([c, s])),
    }


def align(contacts, method="lines"):
    """Hand yaw and spread that put the fingers on given contact points.

    Used for grasps chosen without the hand's kinematics (the paper's
    method); grasps from the ``reach`` method carry their configuration.

    Parameters
    ----------
    contacts : dict of name to (2,) array
        Contact points in the hand's top-view frame (m, palm centre at the
        origin, world axes).
    method : {"lines", "paper"}
        ``"paper"`` turns F3 onto its contact direction and sets ``phi``
        from the directions of F1's and F2's contacts seen from the palm
        centre (the paper's approximation, fingers on lines through the
        centre). ``"lines"`` models the real finger lines: F3 as before,
        and ``phi`` such that the F1 and F2 lines, through their own
        pivots, pass as near as they can to their contacts (the mean of
        the two exact solutions, as the spread couples them).

    Returns
    -------
    dict
        ``yaw`` and ``phi`` (rad), ``spread`` (rad, ``pi - phi``) and
        ``miss`` (m): each contact's distance from its finger's line.
    """
    if method not in ("lines", "paper"):
        raise InvalidInput(f"{method!r} is not a valid alignment, must be one of 'lines', 'paper'")
    p = {k: np.asarray(v, float) for k, v in contacts.items()}
    yaw = float(np.arctan2(p["F3"][1], p["F3"][0]))

    def wrap(a):  # F1 and F2 angles from F3, measured away from F3: in [0, 2 pi)
        return a % (2 * np.pi)

    if method == "paper":
        phi1 = wrap(yaw - np.arctan2(p["F1"][1], p["F1"][0]))
        phi2 = wrap(np.arctan2(p["F2"][1], p["F2"][0]) - yaw)
    else:
        lines = finger_lines(yaw, np.pi / 2)  # pivots depend on yaw only
        d1 = p["F1"] - lines["F1"][0]
        d2 = p["F2"] - lines["F2"][0]
        phi1 = wrap(yaw - np.arctan2(d1[1], d1[0]))
        phi2 = wrap(np.arctan2(d2[1], d2[0]) - yaw)
    phi = (phi1 + phi2) / 2
    if not 0.0 <= phi <= np.pi:
        raise InvalidInput(
            f"the hand cannot reach these contacts: they need phi = {np.rad2deg(phi):.1f} deg, outside [0, 180]"
        )
    phi = float(phi)
    miss = {}
    for name, (point, direction) in finger_lines(yaw, phi).items():
        rel = p[name] - point
        miss[name] = float(abs(rel[0] * direction[1] - rel[1] * direction[0]))
    return {"yaw": yaw, "phi": phi, "spread": np.pi - phi, "miss": miss}


def tip_height(q):
    """Height (m) of a fingertip's end-cap centre above the palm at proximal angle `q` (rad)."""
    return 0.016 + PROXIMAL_LENGTH * np.cos(q) + DISTAL_LENGTH * np.cos(q * (1 + DISTAL_COUPLING))
