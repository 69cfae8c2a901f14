"""Task setup files: what a person chose for one shaping task, as versioned JSON.

A setup holds the image or camera it was made on, the crop (ROI) and the
click on the object, the segmentation parameters, the desired contour in
image pixels and the selection parameters::

    {
      "version": 2,
      "image": "frame.png",           # or null
      "camera": null,                  # or a camera spec, e.g. "device:0"
      "roi": [x, y, w, h],             # or null
      "point": [x, y],
      "segmentation": {"hue_tol": 10, "sat_tol": 80, "val_tol": 80},
      "desired": [[x, y], ...],
      "selection": {"step_deg": 1.0, "tolerance_deg": 2.0, "min_spread_deg": 90.0,
                    "method": "paper", "hand": "barrett"},
      "grasp": {"rank": 0, "method": "paper", "theta_c_deg": 20.0,   # or null: the best one
                "phi_deg": 120.0, "finger_theta_deg": [140.0, 260.0, 20.0], "total_delta_r": 29.5,
                "config": {"yaw_deg": 20.0, "spread_deg": 60.0},      # reach: the hand's configuration
                "score": null}                                         # reach: its ranking score
    }

``grasp`` (new in version 2) is the ranked grasp the user picked in the
setup window: its rank among ``select_grasp``'s ranked grasps and what it
was, so a reader can check that the same grasp is found again
(:func:`chosen_grasp`). Version 1 files (no ``grasp``) are still read.

``select``, ``run`` and (for the selection part) ``simulate`` accept it
through ``--setup``. A malformed or older file is a clear error naming the
field.
"""

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._files import atomic_path, existing_file
from .contours import as_contour, wrap_deg
from .errors import InvalidInput

__all__ = ["TaskSetup", "load_setup", "save_setup", "chosen_grasp", "SETUP_FILE_VERSION"]

SETUP_FILE_VERSION = 2
SAVED_GRASP_TOLERANCE_DEG = 5.0  # (deg) a best grasp this far from the saved one is said (another image?)
READABLE_VERSIONS = (1, 2)
GRASP_KEYS = ("rank", "theta_c_deg", "phi_deg", "finger_theta_deg", "total_delta_r")
GRASP_OPTIONAL_KEYS = ("method", "config", "score")
SEGMENTATION_KEYS = {"hue_tol", "sat_tol", "val_tol", "neighbourhood", "close_px", "min_area", "refine",
                     "smooth_px", "l_weight", "max_fill", "shading", "star"}
SELECTION_KEYS = {"step_deg", "tolerance_deg", "min_spread_deg", "method", "hand", "px_per_mm"}


@dataclass(frozen=True)
class TaskSetup:
    """A task setup; see the module docstring for the fields."""

    point: tuple
    desired: np.ndarray = field(repr=False)
    roi: tuple = None
    segmentation: dict = field(default_factory=dict)
    selection: dict = field(default_factory=dict)
    image: str = None
    camera: str = None
    grasp: dict = None

    def to_dict(self):
        return {
            "version": SETUP_FILE_VERSION,
            "image": self.image,
            "camera": self.camera,
            "roi": list(self.roi) if self.roi is not None else None,
            "point": list(self.point),
            "segmentation": dict(self.segmentation),
            "desired": np.asarray(self.desired).tolist(),
            "selection": dict(self.selection),
            "grasp": None if self.grasp is None else dict(self.grasp),
        }


def _numbers(value, count, name, where):
    if not (isinstance(value, (list, tuple)) and len(value) == count
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value)):
        raise InvalidInput(f"{where}: field '{name}' must be {count} finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


def from_dict(data, where="setup"):
    """Validate a setup dict (as read from JSON) into a TaskSetup."""
    if not isinstance(data, dict):
        raise InvalidInput(f"{where}: must be a JSON object")
    version = data.get("version")
    if version is None:
        raise InvalidInput(f"{where}: field 'version' is missing (this shapegrasp reads version {SETUP_FILE_VERSION})")
    if version not in READABLE_VERSIONS or isinstance(version, bool):
        age = "older than" if isinstance(version, int) and version < min(READABLE_VERSIONS) else "not"
        raise InvalidInput(f"{where}: field 'version' is {version!r}, {age} a version this shapegrasp reads "
                           f"({', '.join(map(str, READABLE_VERSIONS))})")
    fields = {"version", "image", "camera", "roi", "point", "segmentation", "desired", "selection"}
    unknown = set(data) - fields - ({"grasp"} if version >= 2 else set())
    if unknown:
        raise InvalidInput(f"{where}: unknown field '{sorted(unknown)[0]}'")
    if "point" not in data:
        raise InvalidInput(f"{where}: field 'point' is missing")
    point = _numbers(data["point"], 2, "point", where)
    roi = data.get("roi")
    roi = None if roi is None else _numbers(roi, 4, "roi", where)
    if "desired" not in data:
        raise InvalidInput(f"{where}: field 'desired' is missing")
    try:
        desired = as_contour(data["desired"], "field 'desired'")
    except InvalidInput as exc:
        raise InvalidInput(f"{where}: {exc}") from None
    out = {}
    for name, allowed in (("segmentation", SEGMENTATION_KEYS), ("selection", SELECTION_KEYS)):
        value = data.get(name) or {}
        if not isinstance(value, dict):
            raise InvalidInput(f"{where}: field '{name}' must be an object")
        bad = set(value) - allowed
        if bad:
            raise InvalidInput(f"{where}: field '{name}.{sorted(bad)[0]}' is not known, must be one of "
                               f"{', '.join(sorted(allowed))}")
        out[name] = value
    for key in ("image", "camera"):
        if data.get(key) is not None and not isinstance(data[key], str):
            raise InvalidInput(f"{where}: field '{key}' must be a string or null")
    return TaskSetup(point=point, desired=desired, roi=roi, segmentation=out["segmentation"],
                     selection=out["selection"], image=data.get("image"), camera=data.get("camera"),
                     grasp=_grasp(data.get("grasp"), where))


def _grasp(value, where):
    if value is None:
        return None
    if (not isinstance(value, dict) or not set(GRASP_KEYS) <= set(value)
            or not set(value) <= set(GRASP_KEYS) | set(GRASP_OPTIONAL_KEYS)):
        raise InvalidInput(f"{where}: field 'grasp' must be null or an object with {', '.join(GRASP_KEYS)} "
                           f"(and optionally {', '.join(GRASP_OPTIONAL_KEYS)})")
    rank = value["rank"]
    if not isinstance(rank, int) or isinstance(rank, bool) or rank < 0:
        raise InvalidInput(f"{where}: field 'grasp.rank' must be an integer >= 0, got {rank!r}")
    out = {"rank": rank}
    for key in ("theta_c_deg", "phi_deg", "total_delta_r"):
        out[key] = _numbers([value[key]], 1, f"grasp.{key}", where)[0]
    fingers = value["finger_theta_deg"]
    out["finger_theta_deg"] = list(_numbers(fingers, len(fingers) if isinstance(fingers, list) else -1,
                                            "grasp.finger_theta_deg", where))
    method, config, score = value.get("method"), value.get("config"), value.get("score")
    if method is not None and not isinstance(method, str):
        raise InvalidInput(f"{where}: field 'grasp.method' must be a string or null")
    if config is not None:
        if not isinstance(config, dict) or not all(isinstance(k, str) for k in config):
            raise InvalidInput(f"{where}: field 'grasp.config' must be an object of numbers or null")
        config = dict(zip(config, _numbers(list(config.values()), len(config), "grasp.config", where)))
    if score is not None:
        score = _numbers([score], 1, "grasp.score", where)[0]
    optional = {"method": method, "config": config, "score": score}
    out.update({k: optional[k] for k in GRASP_OPTIONAL_KEYS if k in value})
    return out


def chosen_grasp(setup, best):
    """The grasp the setup's user picked, from `best` (what ``select_grasp`` returns for its target).

    Parameters
    ----------
    setup : TaskSetup
    best : Grasp

    Returns
    -------
    Grasp
        ``best`` itself when the setup picked none (or the best one), else
        ``best.option(rank)``.

    Raises
    ------
    InvalidInput
        The picked grasp is no longer at its rank (other settings, another image).

    Warns
    -----
    UserWarning
        The setup picked the best grasp, and this image's best is more than
        ``SAVED_GRASP_TOLERANCE_DEG`` from the saved one (another image, or
        other settings).
    """
    if setup.grasp is None:
        return best
    if setup.grasp["rank"] == 0:  # "the best": this image's, said when it is far from the saved one
        g = setup.grasp
        moved = max(abs(wrap_deg(best.theta_c_deg - g["theta_c_deg"])), abs(best.phi_deg - g["phi_deg"]))
        if moved > SAVED_GRASP_TOLERANCE_DEG:
            warnings.warn(f"the best grasp here (theta_c {best.theta_c_deg:g} deg, phi {best.phi_deg:g} deg) is "
                          f"{moved:.1f} deg from the one the setup saved (theta_c {g['theta_c_deg']:g}, phi "
                          f"{g['phi_deg']:g}): the image or the settings are not the setup's; the best here is used",
                          stacklevel=2)
        return best
    g = setup.grasp
    rank = g["rank"]
    if rank < len(best.ranked) and g.get("method") in (None, best.method):
        opt = best.ranked[rank]
        if g.get("config") is not None and opt.config is not None:
            same = set(opt.config) == set(g["config"]) and all(
                abs(opt.config[k] - g["config"][k]) < 1e-6 for k in opt.config)
        else:
            same = abs(opt.theta_c_deg - g["theta_c_deg"]) < 1e-6 and abs(opt.phi_deg - g["phi_deg"]) < 1e-6
        if same:
            return best.option(rank)
    raise InvalidInput(f"the setup's grasp of rank {rank} (0 = best; theta_c {g['theta_c_deg']:g} deg, phi {g['phi_deg']:g} deg) "
                       f"is not at that rank among the {len(best.ranked)} grasps found now: "
                       "set it up again on this image")


def load_setup(path):
    """Read and validate a setup file."""
    path = existing_file(path, "setup file")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidInput(f"setup file '{path}' is not valid JSON: {exc}") from None
    return from_dict(data, f"setup file '{path}'")


def save_setup(setup, path):
    """Write a setup file atomically, with the mode the umask gives a new file."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(setup.to_dict(), indent=1))
    return path
