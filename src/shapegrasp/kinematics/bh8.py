"""Kinematics of the Barrett BH8-series hand (BH8-262), in Barrett's conventions.

The geometry is Barrett's own Denavit-Hartenberg table (BH8-series manual,
section 9.5 "Kinematics"; the same table is on Barrett's support wiki,
``Hand/280/KinematicsJointRangesConversionFactors``), written out with its
source in ``docs/bh262_kinematics.md``. ``bh262.xml`` builds the simulated
hand from these values and ``tests/test_kinematics.py`` checks that both
give the table's forward kinematics.

Barrett's table (modified, Craig's, D-H parameters; finger ``k`` is F1, F2
or F3, with ``r = -1, 1, 0`` and ``j = 1, 1, -1``):

======  ==========  =========  ======  ======================
frame   a(i-1)      alpha(i-1) d(i)    theta(i)
======  ==========  =========  ======  ======================
k1      r Aw        0          Dw      r theta_k1 - j pi / 2
k2      A1          pi / 2     0       theta_k2 + Phi2
k3      A2          0          0       theta_k3 + Phi3
kT      A3          -pi / 2    D3      0
======  ==========  =========  ======  ======================

``theta_k1`` is the spread (0-180 deg, F1 and F2 together), ``theta_k2``
the proximal ("inner link") joint, ``theta_k3`` the distal ("outer link")
joint, coupled to about a third of ``theta_k2`` (``DISTAL_COUPLING``; the
breakaway clutch is not modelled). ``Dw`` is the wrist-to-knuckle height of
the arm mount; this project measures heights from the knuckle plane
instead (``Dw = 0`` here, ``KNUCKLE_HEIGHT`` above the palm's top face in
the simulation).

Conventions (the whole project keeps to them)
---------------------------------------------
* **Barrett's palm frame** (``palm`` in function names): origin at the palm
  centre in the knuckle plane, ``z`` out of the palm towards the fingers,
  F3 along ``+y``, F1's spread pivot at ``x = -Aw`` and F2's at ``+Aw``.
* **Zero and sign of the joints** (Barrett's): proximal 0 is the link in
  the palm plane pointing outward; positive closes (the link rises off the
  palm, then curls over it); 140 deg is the end of travel. Spread 0 puts F1
  and F2 side by side opposite F3, 180 deg folds them next to F3. Seen from
  the finger side (looking down ``-z``), **F1 is counter-clockwise of F3 by
  ``phi = pi - spread``** and F2 clockwise. Radians everywhere; the driver's
  counts and the simulated hand's joints mean the same angles.
* **The hand frame** (``hand`` here, the simulation's ``hand`` body before
  its yaw): Barrett's palm frame turned by -90 deg about ``z``, so that F3
  points along ``+x``: ``x_hand = y_palm``, ``y_hand = -x_palm``. F1's pivot
  is then at ``y = +Aw``. The top-view functions (:func:`finger_lines`,
  :func:`align`) work in it, turned by the hand's ``yaw`` (counter-clockwise
  seen from above, the world's convention; the overhead camera's image
  angles are minus world angles, so in the image F1 is at ``yaw - phi``,
  counter-clockwise of F3 on the screen).

In the top view each finger moves in a vertical plane through its *anchor*
(the palm centre for F3, its spread pivot for F1 and F2), so its path is a
line that misses the palm centre by ``Aw |cos phi|``. Along it, the
fingertip (frame ``kT``: the inner edge of the distal pad's end) is at
``s`` from the anchor and ``z`` above the knuckle plane (:func:`reach`).

The selection model's top-view travel (``TRAVEL``) and contact patch
(``TIP_RADIUS``) are the fast model that :mod:`shapegrasp.reach` and the
fake scene use; they are a top-view simplification of these kinematics (see
``docs/bh262_kinematics.md``).
"""

import numpy as np

from ..errors import InvalidInput

__all__ = [
    "AW", "A1", "A2", "A3", "D3", "PHI2", "PHI3", "DH_SIGNS", "DISTAL_COUPLING", "PAD_WIDTH", "PAD_THICKNESS", "PAD_FLAT_HALF",
    "PIVOT_OFFSET", "PALM_OFFSET", "PROXIMAL_LENGTH", "DISTAL_LENGTH", "PROXIMAL_RANGE_DEG", "SPREAD_RANGE_DEG",
    "TIP_RADIUS", "TRAVEL", "CONTACT_ANGLE_DEG", "PALM_TO_HAND",
    "dh_transform", "finger_frames", "fingertip", "reach", "proximal_for_reach", "finger_lines", "align",
]

# Barrett's D-H table (BH8-series manual section 9.5; docs/bh262_kinematics.md). Lengths in metres.
AW = 0.025  # (m) spread pivots from the palm centre (F1 at -x, F2 at +x of Barrett's palm frame)
A1 = 0.050  # (m) spread pivot (F3: palm centre) to the proximal joint
A2 = 0.070  # (m) proximal link
A3 = 0.050  # (m) distal link, along its axis
D3 = 0.0095  # (m) fingertip pad offset from the distal link's axis, towards the closing side
PHI2 = 0.0  # (rad) proximal joint offset
PHI3 = np.deg2rad(42.0)  # (rad) the distal link's fixed bend
DH_SIGNS = {"F1": (-1, 1), "F2": (1, 1), "F3": (0, -1)}  # (r, j) of each finger in the table
DISTAL_COUPLING = 1.0 / 3.0  # distal angle per proximal angle (the BH8's 140 : 48 deg, about 1/3)
PAD_WIDTH = 0.023  # (m) the fingertip pad across the finger, about 23 mm (not in the table; issue 13's model check)
PAD_THICKNESS = 2 * D3  # (m) the distal link as modelled: its axis midway between pad and back
PAD_FLAT_HALF = PAD_WIDTH / 2 - D3  # (m) the rounded end's flat middle, each side of the line (its capsule's half-length)

PROXIMAL_RANGE_DEG = (0.0, 140.0)
SPREAD_RANGE_DEG = (0.0, 180.0)
CONTACT_ANGLE_DEG = 68.0  # proximal angle at which the fingertip is 35 mm from its anchor (the sponge's radius)

# Names the rest of the project uses for the top view.
PIVOT_OFFSET = AW
PALM_OFFSET = A1
PROXIMAL_LENGTH = A2
DISTAL_LENGTH = A3
# The selection model's top view (reach.py, fakesim.py): contact surface from the anchor, closed .. open (m),
# and the half-width of the contact patch it dents. Kept from the capsule model; see docs/bh262_kinematics.md.
TIP_RADIUS = 0.010  # (m)
TRAVEL = (0.005, PALM_OFFSET - TIP_RADIUS)  # (m)
FINGERS = ("F1", "F2", "F3")

PALM_TO_HAND = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # rotation: palm frame -> hand frame


def dh_transform(a, alpha, d, theta):
    """One modified (Craig) D-H step: ``Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d)``, ``(4, 4)``."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def _finger(finger):
    if finger not in DH_SIGNS:
        raise InvalidInput(f"{finger!r} is not a BH8 finger, must be one of 'F1', 'F2', 'F3'")
    return DH_SIGNS[finger]


def finger_frames(finger, spread, proximal, distal=None):
    """Barrett's frames ``k1``, ``k2``, ``k3``, ``kT`` of one finger, in Barrett's palm frame.

    Parameters
    ----------
    finger : {"F1", "F2", "F3"}
    spread : float
        ``theta_k1`` (rad, 0 = F1 and F2 opposite F3); F3 ignores it.
    proximal : float
        ``theta_k2`` (rad, Barrett's zero: the link in the palm plane, pointing outward).
    distal : float, optional
        ``theta_k3`` (rad); by default ``DISTAL_COUPLING * proximal``.

    Returns
    -------
    list of 4 (4, 4) float ndarray
        Homogeneous transforms of frames k1 (spread), k2 (proximal joint),
        k3 (distal joint) and kT (fingertip), lengths in metres.
    """
    r, j = _finger(finger)
    distal = DISTAL_COUPLING * proximal if distal is None else distal
    rows = [
        (r * AW, 0.0, 0.0, r * spread - j * np.pi / 2),
        (A1, np.pi / 2, 0.0, proximal + PHI2),
        (A2, 0.0, 0.0, distal + PHI3),
        (A3, -np.pi / 2, D3, 0.0),
    ]
    frames, t = [], np.eye(4)
    for row in rows:
        t = t @ dh_transform(*row)
        frames.append(t)
    return frames


def fingertip(finger, spread, proximal, distal=None, frame="palm"):
    """The fingertip (frame ``kT``'s origin) of one finger: ``(3,)`` metres.

    `frame` is ``"palm"`` (Barrett's palm frame) or ``"hand"`` (the hand
    frame, F3 along ``+x``; see the module docstring).

    Examples
    --------
    >>> np.round(1e3 * fingertip("F3", 0.0, np.deg2rad(68.0), frame="hand"), 1).tolist()
    [35.4, 0.0, 95.2]
    """
    p = finger_frames(finger, spread, proximal, distal)[-1][:3, 3]
    if frame == "palm":
        return p
    if frame == "hand":
        return PALM_TO_HAND @ p
    raise InvalidInput(f"{frame!r} is not a valid frame, must be one of 'palm', 'hand'")


def reach(proximal, distal=None):
    """Where the fingertip is in its finger's plane: ``(s, z)`` (m).

    ``s`` is along the finger's top-view line from its anchor (outward
    positive), ``z`` above the knuckle plane; the same for every finger and
    spread (the table's rows k2..kT written in the finger's plane).

    Parameters
    ----------
    proximal : float or ndarray
        ``theta_k2`` (rad).
    distal : float or ndarray, optional
        ``theta_k3`` (rad); by default coupled.

    Examples
    --------
    >>> s, z = reach(np.deg2rad(68.0))
    >>> round(1e3 * float(s), 1), round(1e3 * float(z), 1)
    (35.4, 95.2)
    """
    q = np.asarray(proximal, float)
    distal = DISTAL_COUPLING * q if distal is None else np.asarray(distal, float)
    a2 = q + PHI2
    a3 = a2 + distal + PHI3
    s = A1 + A2 * np.cos(a2) + A3 * np.cos(a3) - D3 * np.sin(a3)
    z = A2 * np.sin(a2) + A3 * np.sin(a3) + D3 * np.cos(a3)
    return s, z


_Q_TABLE = np.deg2rad(np.linspace(0.0, PROXIMAL_RANGE_DEG[1], 2801))
_S_TABLE = reach(_Q_TABLE)[0]
_S_MIN_INDEX = int(np.argmin(_S_TABLE))


def proximal_for_reach(s):
    """The proximal angle (rad) that puts the coupled fingertip at `s` (m) from its anchor.

    ``s`` falls as the finger closes, from 151 mm (open, in the palm plane)
    to its least, -30 mm at 133 deg; this inverts that closing branch.
    Raises InvalidInput for an `s` outside it.

    Examples
    --------
    >>> round(float(np.rad2deg(proximal_for_reach(0.035))), 1)
    68.2
    """
    s = float(s)
    lo, hi = _S_TABLE[_S_MIN_INDEX], _S_TABLE[0]
    if not lo <= s <= hi:
        raise InvalidInput(f"the BH8 fingertip reaches {1e3 * lo:.0f} to {1e3 * hi:.0f} mm from its anchor, "
                           f"not {1e3 * s:.1f} mm")
    branch_s, branch_q = _S_TABLE[: _S_MIN_INDEX + 1][::-1], _Q_TABLE[: _S_MIN_INDEX + 1][::-1]
    return float(np.interp(s, branch_s, branch_q))


def finger_lines(yaw, phi):
    """Each finger's path in the top view, world frame.

    Parameters
    ----------
    yaw : float
        Hand rotation about the palm normal (rad, counter-clockwise seen
        from above); F3 points along ``yaw``.
    phi : float
        Angle from F3 to F1 and F2 (rad); the spread joint is ``pi - phi``.
        F1 is at ``yaw + phi`` (counter-clockwise of F3 seen from above, the
        finger side: Barrett's convention), F2 at ``yaw - phi``.

    Returns
    -------
    dict of name to (point, direction)
        The anchor (m) and the outward unit direction; the finger closes
        along ``-direction``.

    Examples
    --------
    >>> lines = finger_lines(0.0, np.pi / 2)
    >>> [np.round(lines[f][0], 3).tolist() for f in ("F1", "F2", "F3")]
    [[0.0, 0.025], [0.0, -0.025], [0.0, 0.0]]
    >>> [np.round(lines[f][1], 3).tolist() for f in ("F1", "F2", "F3")]
    [[0.0, 1.0], [0.0, -1.0], [1.0, 0.0]]
    """
    c, s = np.cos(yaw), np.sin(yaw)

    def rot(x, y):
        return np.array([c * x - s * y, s * x + c * y])

    return {
        "F1": (rot(0.0, PIVOT_OFFSET), np.array([np.cos(yaw + phi), np.sin(yaw + phi)])),
        "F2": (rot(0.0, -PIVOT_OFFSET), np.array([np.cos(yaw - phi), np.sin(yaw - phi)])),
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
        origin, world axes: counter-clockwise seen from above).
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
        phi1 = wrap(np.arctan2(p["F1"][1], p["F1"][0]) - yaw)
        phi2 = wrap(yaw - np.arctan2(p["F2"][1], p["F2"][0]))
    else:
        lines = finger_lines(yaw, np.pi / 2)  # pivots depend on yaw only
        d1 = p["F1"] - lines["F1"][0]
        d2 = p["F2"] - lines["F2"][0]
        phi1 = wrap(np.arctan2(d1[1], d1[0]) - yaw)
        phi2 = wrap(yaw - np.arctan2(d2[1], d2[0]))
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
