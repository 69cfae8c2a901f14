"""Sweep mode: the MuJoCo loop without rendering, the object's contour projected from its state.

A camera frame costs MuJoCo an offscreen render (about 6 ms at 640x480 on
these machines) for what the loop then reduces to one contour.
:class:`ProjectedCamera` replaces the rendered camera: each frame it steps
the physics exactly as :class:`shapegrasp.simulation.SimCamera` does, takes
the object's flex vertices (:meth:`Simulation.vertices`), projects the
outer ring of every vertex layer into the camera
(:meth:`Simulation.world_to_pixel`, the camera's own perspective) and fills
them in the object's colour on a plain background (``cv2.fillPoly``, about
0.1 ms). The loop segments that frame as it would a real one.

Fidelity is measured, not assumed: every ``validate_every`` frames the
scene is also rendered by MuJoCo, both frames are segmented, and the
contours compared (symmetric Chamfer distance in px and IoU of the two
regions); :func:`run_sweep` reports them with the real-time factor.
"""

import time
import warnings

import cv2
import numpy as np

from ..cameras.sources import Source
from ..metrics import chamfer, iou
from ..simulation import SimCamera

__all__ = ["ProjectedCamera", "run_sweep", "SWEEP_MATERIAL"]

# A coarse flex (one tetrahedron layer, 10 mm mesh; the default is 2 layers, 7.5 mm): about 2.5x faster again,
# but not faithful (on the demo task the global error ends at 19.7 px^2 instead of 6.9, 'diverging'), so it is
# an option (run_sweep(coarse=True)), not what the benchmark's sweep back end uses. See the README.
SWEEP_MATERIAL = {"layers": 1, "mesh_size": 0.010}

BACKGROUND_BGR = (40, 42, 45)
SUBPIXEL_BITS = 4


def _boundary_rings(obj, n_vertices):
    """Flex vertex indices of the outline ring of each layer, in outline order."""
    from ..soft_objects import tetrahedralize

    vertices, _ = tetrahedralize(obj.outline, obj.thickness, obj.mesh_size, obj.layers)
    if len(vertices) != n_vertices:
        raise ValueError("the flex does not have the tetrahedralized vertices")
    per_layer = n_vertices // (obj.layers + 1)
    layer0 = vertices[:per_layer, :2]
    # the outline ring comes first in each layer (tetrahedralize stacks boundary, then lattice points)
    path = obj.outline
    seg_a, seg_b = path, np.roll(path, -1, axis=0)
    ab = seg_b - seg_a
    t = np.clip(np.einsum("ijk,jk->ij", layer0[:, None, :] - seg_a[None], ab) / np.einsum("jk,jk->j", ab, ab), 0, 1)
    dist = np.linalg.norm(layer0[:, None, :] - (seg_a[None] + t[..., None] * ab[None]), axis=2).min(axis=1)
    on = dist < 1e-7
    ring = int(np.argmin(on)) if not on.all() else per_layer  # the leading run of on-outline points
    return [np.arange(ring) + layer * per_layer for layer in range(obj.layers + 1)]


class ProjectedCamera(Source):
    """Frames drawn from the simulated object's projected contour (see the module docstring).

    Parameters
    ----------
    sim : shapegrasp.simulation.Simulation
    validate_every : int
        Also render with MuJoCo and compare every this many frames (0: never).
    """

    def __init__(self, sim, validate_every=0):
        self.sim = sim
        self.validate_every = int(validate_every)
        self._rings = _boundary_rings(sim.obj, len(sim.vertices()))
        self._colour = tuple(int(c) for c in np.round(np.array(sim.obj.rgba[:3])[::-1] * 255))
        cfg = sim.config
        self._background = np.empty((cfg.height, cfg.width, 3), np.uint8)
        self._background[:] = BACKGROUND_BGR
        self._clock = SimCamera(sim)
        self._frames = 0
        self.validation = []  # (t, chamfer_px, iou) per validated frame
        self.seconds = {"project": 0.0, "validate": 0.0}

    def contour(self):
        """The object's outer outline in the image: each layer's ring projected, ``list of (N, 2)``."""
        v = self.sim.vertices()
        return [self.sim.world_to_pixel(v[ring]) for ring in self._rings]

    def frame(self):
        """The projected frame, ``(H, W, 3) uint8`` BGR."""
        img = self._background.copy()
        scale = float(1 << SUBPIXEL_BITS)
        for ring in self.contour():
            cv2.fillPoly(img, [np.round(ring * scale).astype(np.int32)], self._colour, cv2.LINE_AA, SUBPIXEL_BITS)
        return img

    def _compare(self, projected):
        from ..segmentation import extract_object

        click = self.sim.world_to_pixel(self.sim.object_centroid()[None, :2])[0]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = extract_object(projected, click)
            b = extract_object(self.sim.render(), click)
        self.validation.append((self.sim.time, chamfer(a.contour, b.contour, spacing_px=1.0),
                                iou(a.contour, b.contour)))

    def read(self):
        self._clock.advance()  # the simulated camera's own frame timing
        self._frames += 1
        t0 = time.perf_counter()
        img = self.frame()
        t1 = time.perf_counter()
        self.seconds["project"] += t1 - t0
        if self.validate_every and self._frames % self.validate_every == 1:
            self._compare(img)
            self.seconds["validate"] += time.perf_counter() - t1
        return self.sim.time, img

    def peek(self):
        return self.sim.time, self.frame()


def run_sweep(obj="sponge-disk", target=None, *, validate_every=15, coarse=False, **kwargs):
    """One MuJoCo run in sweep mode (:func:`shapegrasp.experiment.run_simulation`, projected camera).

    Parameters
    ----------
    obj, target
        As for ``run_simulation`` (`target` None: its default).
    validate_every : int
        Frames between validations against the rendered camera.
    coarse : bool
        Use the coarse flex ``SWEEP_MATERIAL`` (faster, not faithful; see
        its comment) instead of the object's own mesh.
    **kwargs
        Passed to ``run_simulation`` (``duration``, ``seed``, ...).

    Returns
    -------
    dict
        The run's summary plus ``sweep``: ``validated_frames``,
        ``chamfer_px`` (mean and max), ``iou`` (min and mean), and the
        real-time factor of the loop with validation time left out.
    """
    from ..experiment import DEFAULT_TARGET, run_simulation

    cams = []

    def wrap(camera, scene):
        cams.append(ProjectedCamera(scene.sim, validate_every))
        return cams[0]

    material = dict(kwargs.pop("material", None) or {})
    if coarse:
        material = {**SWEEP_MATERIAL, **material}
    kwargs.setdefault("video", False)
    summary = run_simulation(obj, DEFAULT_TARGET if target is None else target, wrap_camera=wrap,
                             material=material or None, **kwargs)
    cam = cams[0]
    v = np.array([row[1:] for row in cam.validation]) if cam.validation else np.zeros((0, 2))
    loop = summary["loop_wall_seconds"] - cam.seconds["validate"]
    summary["sweep"] = {
        "validated_frames": len(v),
        "chamfer_px_mean": float(v[:, 0].mean()) if len(v) else None,
        "chamfer_px_max": float(v[:, 0].max()) if len(v) else None,
        "iou_min": float(v[:, 1].min()) if len(v) else None,
        "iou_mean": float(v[:, 1].mean()) if len(v) else None,
        "real_time_factor": summary["sim_seconds"] / loop if loop > 0 else None,
        "project_ms_per_frame": 1e3 * cam.seconds["project"] / max(cam._frames, 1),
    }
    return summary
