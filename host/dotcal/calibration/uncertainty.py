"""The model error a calibration should expect, from its own parameter covariance.

`camera.model_difference` measures how far a recovered model is from the
true one when the truth is known (renders). With real images it is not, but
the solver's covariance of the intrinsics says how far the model is likely to
be from the one the same rig would give without noise. Propagated to the
projection of rays over the image, it gives the same two figures as
`model_difference`:

- plain: the error of the projection of a fixed camera-frame ray;
- rotation-compensated: what is left after removing the best-fitting small
  rotation of all rays (the part of a principal-point error that looks like
  a rotation of the camera is taken out), as mrcal does.

Both are to first order: the projection is linearised in the intrinsics and in
the rotation. ``rms`` is sqrt(E[mean over the image of |error|^2]); ``max`` is
the largest per-pixel sqrt(E[|error|^2]) (the worst pixel's RMS over noise
draws).

Two noise models stand behind the covariance, and every figure takes, pixel by
pixel, the larger of the two, so that neither can make it optimistic:

- independent: every residual independent with one sigma (sigma^2 (J^T J)^-1),
  right for a detector whose errors are noise;
- per view: the views independent, the dots of one view not (the cluster-robust
  covariance S^-1 (sum of each view's score outer product) S^-1). Real dot
  boards give residuals that are smooth fields over a view (a bowed sheet,
  blur, lighting), which the first model counts as a hundred independent
  observations when they are a few. With fewer views than the solver's
  MIN_VIEWS_FOR_VIEW_COVARIANCE (6) this one is not estimated and the report says so.

Where no dot was ever seen the figures are extrapolations of the lens model:
right only if the lens follows the model there. `extrapolated_mask` marks that
region (farther from every observed dot than the dots' own spacing), and the
result names its fraction of the image.

`honest_map` makes the map and that region once for a solve; `honest_summary` states the
result's figures from it and the report (`dotcal.report.maps`) draws it. Which intrinsics a
free parameter moves is the solver's own parameter map (`_native.parameter_map`).
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.camera import CameraLike, as_camera, pixel_grid

#: With fewer views the solver gives no per-view covariance (its kMinViewsForViewCovariance).
MIN_VIEWS_FOR_VIEW_COVARIANCE: int = _native.MIN_VIEWS_FOR_VIEW_COVARIANCE
#: Where the per-view model is this many times the independent one (RMS, rotation
#: removed) or more, the report says the residuals are correlated within views.
CORRELATED_RATIO = 1.5


def projection_jacobians(
    camera: CameraLike, free_names: Sequence[str], step: int = 32
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pixels N x 2, d pixel / d free intrinsics 2N x k, d pixel / d ray rotation 2N x 3) at the
    rays the model gives to a grid of pixels (rows u0, v0, u1, v1, ...). Both analytic, from the
    native model: the rotation's through the point Jacobian, since rotating ray r by a small w
    moves it by w x r = -[r]x w."""
    cam = as_camera(camera)
    pixels = pixel_grid(cam.width, cam.height, step)
    rays, valid = cam.rays(pixels)
    pixels, rays = pixels[valid], rays[valid]
    _, d_intrinsics, d_point = cam.project_with_jacobians(rays)
    # The solver's own map from its free parameters to the 13 intrinsics (13 x k).
    directions = _native.parameter_map(list(free_names))
    j_theta = (d_intrinsics @ directions).reshape(-1, len(free_names))
    cross = np.zeros((len(rays), 3, 3))
    cross[:, 0, 1], cross[:, 0, 2] = -rays[:, 2], rays[:, 1]
    cross[:, 1, 0], cross[:, 1, 2] = rays[:, 2], -rays[:, 0]
    cross[:, 2, 0], cross[:, 2, 1] = -rays[:, 1], rays[:, 0]
    j_rot = -(d_point @ cross).reshape(-1, 3)
    return pixels, j_theta, j_rot


def _per_pixel(jac: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """E|error|^2 at each pixel: trace of J_i C J_i^T over the pixel's two rows."""
    spread = np.einsum("ij,jk,ik->i", jac, covariance, jac)
    return spread.reshape(-1, 2).sum(axis=1)


def _usable(covariance: Any, k: int) -> np.ndarray | None:
    if covariance is None:
        return None
    cov = np.asarray(covariance, dtype=float)
    return cov if cov.shape == (k, k) and np.all(np.isfinite(cov)) else None


@dataclass(frozen=True)
class UncertaintyMap:
    """Expected model error at each pixel of a grid over the image, px (RMS over noise draws)."""

    pixels: np.ndarray  # N x 2
    plain: np.ndarray  # N: the larger of the two noise models
    rotation_compensated: np.ndarray  # N
    plain_independent: np.ndarray  # N: the independent-noise model alone
    rotation_compensated_independent: np.ndarray
    per_view: bool  # whether the per-view model took part

    def summary(self, mask: np.ndarray | None = None) -> dict[str, float]:
        """rms / max, plain and rotation-compensated, over the whole grid or a part of it."""
        keep = np.ones(len(self.pixels), bool) if mask is None else np.asarray(mask, bool)
        if not keep.any():
            nan = float("nan")
            return {"rms": nan, "max": nan, "rms_rotation_compensated": nan, "max_rotation_compensated": nan}
        plain, comp = self.plain[keep], self.rotation_compensated[keep]
        return {
            "rms": float(np.sqrt(np.mean(plain**2))),
            "max": float(plain.max()),
            "rms_rotation_compensated": float(np.sqrt(np.mean(comp**2))),
            "max_rotation_compensated": float(comp.max()),
        }


def uncertainty_map(
    camera: CameraLike,
    free_names: Sequence[str],
    covariance: Any,
    covariance_views: Any = None,
    step: int = 32,
) -> UncertaintyMap | None:
    """The map of both noise models (module docstring); None when the covariance is unusable."""
    k = len(free_names)
    independent = _usable(covariance, k)
    if independent is None:
        return None
    views = _usable(covariance_views, k)
    pixels, j_theta, j_rot = projection_jacobians(camera, free_names, step)
    # The best rotation w = -(Jw^T Jw)^-1 Jw^T J dtheta removes the rotation-like part of the error.
    q, _ = np.linalg.qr(j_rot)
    j_comp = j_theta - q @ (q.T @ j_theta)
    plain_i, comp_i = _per_pixel(j_theta, independent), _per_pixel(j_comp, independent)
    plain, comp = plain_i, comp_i
    if views is not None:
        plain = np.maximum(plain, _per_pixel(j_theta, views))
        comp = np.maximum(comp, _per_pixel(j_comp, views))

    # A variance a few ulps below zero (rounding, where the rotation takes out almost all) is zero.
    def root(v: np.ndarray) -> np.ndarray:
        return np.sqrt(np.maximum(v, 0.0))

    return UncertaintyMap(pixels, root(plain), root(comp), root(plain_i), root(comp_i), views is not None)


def model_uncertainty(
    camera: CameraLike,
    free_names: Sequence[str],
    covariance: Any,
    step: int = 32,
    covariance_views: Any = None,
) -> dict[str, float]:
    """Expected model error over the image, px: rms / max plain and rotation-compensated."""
    m = uncertainty_map(camera, free_names, covariance, covariance_views, step)
    if m is None:
        nan = float("nan")
        return {"rms": nan, "max": nan, "rms_rotation_compensated": nan, "max_rotation_compensated": nan}
    return m.summary()


def observed_spacing_px(observed: np.ndarray, views: np.ndarray) -> float:
    """The dots' own spacing in the image: the median distance from a dot to its nearest
    neighbour in the same view."""
    nearest = []
    for v in np.unique(views):
        pts = observed[views == v]
        if len(pts) < 2:
            continue
        d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        nearest.append(d.min(axis=1))
    return float(np.median(np.concatenate(nearest))) if nearest else float("nan")


def extrapolated_mask(pixels: np.ndarray, observed: np.ndarray, spacing_px: float) -> np.ndarray:
    """True where a pixel is farther from every observed dot than the dots' spacing: the model
    there rests on no observation of its own."""
    if len(observed) == 0 or not np.isfinite(spacing_px):
        return np.ones(len(pixels), bool)
    pixels = np.asarray(pixels, dtype=float)
    observed = np.asarray(observed, dtype=float)
    # Squared distances a block of dots at a time, the block sized so that one pixels x block
    # matrix stays near 2 M doubles (16 MB) whatever the image and the number of dots.
    block = max(1, 2_000_000 // max(len(pixels), 1))
    pixel_sq = (pixels**2).sum(axis=1)
    nearest_sq = np.full(len(pixels), np.inf)
    for start in range(0, len(observed), block):
        chunk = observed[start : start + block]
        d2 = pixel_sq[:, None] + (chunk**2).sum(axis=1)[None, :] - 2.0 * pixels @ chunk.T
        nearest_sq = np.minimum(nearest_sq, d2.min(axis=1))
    return nearest_sq > spacing_px**2


#: The grid a result's own figures and its report's map are computed on, px.
HONEST_STEP_PX = 16


@dataclass(frozen=True)
class HonestMap:
    """What a result's statement of its accuracy rests on: the map of both noise models, and
    the part of it no observed dot is near."""

    map: UncertaintyMap
    observed: np.ndarray  # N x 2: the dots the solve kept, px
    spacing_px: float  # observed_spacing_px of those dots
    extrapolated: np.ndarray  # one bool per map pixel: extrapolated_mask


def used_dots(dots: Sequence[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    """(u v as N x 2, view as N) of the dots a result's table lists, its outliers left out."""
    kept = [d for d in dots if not d.get("outlier")]
    observed = np.array([[d["u"], d["v"]] for d in kept], dtype=float).reshape(-1, 2)
    return observed, np.array([d["view"] for d in kept], dtype=int)


#: The few maps made last, by their inputs: `dotcal calibrate --report` states the figures
#: and then draws the map, and would otherwise make the same map twice.
_MADE: dict[bytes, HonestMap | None] = {}
_MADE_KEEP = 4
_MADE_LOCK = threading.Lock()  # the station may solve on worker threads


def _key(
    camera: CameraLike, free_names: Sequence[str], arrays: Sequence[Any], views: np.ndarray, step: int
) -> bytes:
    cam = as_camera(camera)
    h = hashlib.sha256(repr((cam.to_dict(), list(free_names), step)).encode())
    for a in arrays:
        h.update(b"-" if a is None else np.ascontiguousarray(a, dtype=float).tobytes())
    # The spacing groups dots by view, whatever the views are numbered.
    h.update(np.unique(views, return_inverse=True)[1].astype(np.int64).tobytes())
    return h.digest()


def honest_map(
    camera: CameraLike,
    free_names: Sequence[str],
    covariance: Any,
    covariance_views: Any,
    observed: np.ndarray,
    views: np.ndarray,
    step: int = HONEST_STEP_PX,
) -> HonestMap | None:
    """The map and its extrapolated region from a solve's covariances and kept dots; None when
    the covariance is unusable. Made once for the same inputs (the figures and the report's
    map share it)."""
    key = _key(camera, free_names, (covariance, covariance_views, observed), views, step)
    with _MADE_LOCK:
        if key in _MADE:
            return _MADE[key]
    m = uncertainty_map(camera, free_names, covariance, covariance_views, step)
    made = None
    if m is not None:
        spacing = observed_spacing_px(observed, views)
        made = HonestMap(m, observed, spacing, extrapolated_mask(m.pixels, observed, spacing))
    with _MADE_LOCK:
        while len(_MADE) >= _MADE_KEEP:
            del _MADE[next(iter(_MADE))]
        _MADE[key] = made
    return made


def honest_map_of(result: dict[str, Any]) -> HonestMap | None:
    """honest_map of a result JSON (`dotcal calibrate --json`: its covariance block and dots)."""
    cov = result.get("covariance") or {}
    observed, views = used_dots(result.get("dots") or [])
    return honest_map(
        result["camera"],
        cov.get("free_parameters") or [],
        cov.get("independent"),
        cov.get("per_view"),
        observed,
        views,
    )


def honest_summary(h: HonestMap | None) -> dict[str, Any]:
    """What a result states about its own accuracy: the expected error over the image (the
    larger noise model at each pixel), over the extrapolated region alone, the fraction of the
    image that region takes, and which noise model ruled, with a note for the report."""
    if h is None:
        nan = float("nan")
        unknown = {"rms": nan, "max": nan, "rms_rotation_compensated": nan, "max_rotation_compensated": nan}
        return {"model_uncertainty_px": unknown, "notes": []}
    m, outside = h.map, h.extrapolated
    independent = float(np.sqrt(np.mean(m.rotation_compensated_independent**2)))
    ruling = float(np.sqrt(np.mean(m.rotation_compensated**2)))
    inflation = ruling / independent if independent > 0 else float("nan")
    notes = []
    if not m.per_view:
        notes.append(
            f"uncertainty from the independent-noise model only: fewer than {MIN_VIEWS_FOR_VIEW_COVARIANCE} "
            "views, too few to see whether a view's residuals are correlated"
        )
    elif inflation >= CORRELATED_RATIO:
        notes.append(
            f"residuals are correlated within views: the uncertainty is {inflation:.1f}x what independent "
            "noise would give (the per-view noise model)"
        )
    fraction = float(outside.mean())
    if fraction > 0.0:
        notes.append(
            f"{fraction:.0%} of the image has no dot near it: the model there is extrapolated, and "
            "its uncertainty holds only if the lens follows the model outside the data; "
            "move the board into those parts (the uncertainty map marks them)"
        )
    return {
        "model_uncertainty_px": m.summary(),
        "extrapolated": {
            "fraction": fraction,
            "spacing_px": h.spacing_px,
            "model_uncertainty_px": m.summary(outside),
        },
        "noise_model": {
            "per_view": m.per_view,
            "inflation": inflation,
            "independent_rms_rotation_compensated_px": independent,
        },
        "notes": notes,
    }
