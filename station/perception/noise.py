"""Depth noise of a stereo RGBD camera, applied to a rendered (ideal) depth image.

Model (``perception.noise`` in the scenario, :class:`~ncgrasp.station.perception.config.DepthNoise`):

- per-pixel Gaussian noise along the ray's depth, ``sigma(z) = sigma_at_1m * z**2``
  (z in m). This is the stereo error law ``sigma_z = z**2 sigma_d / (f b)``
  (disparity noise sigma_d, focal length f in px, baseline b); 0.005 m at 1 m
  is, e.g., sigma_d = 0.08 px with f = 320 px and b = 50 mm, a wrist camera of
  the RealSense D4xx class at 640 x 480;
- dropouts at grazing incidence: a pixel whose surface normal makes an angle
  theta with the viewing ray is lost with probability
  ``clip((theta - start) / (full - start), 0, 1)``; normals come from the
  ideal depth by central differences, so depth discontinuities (object
  silhouettes) drop out as well, as stereo matching does there;
- ``model: none`` returns the image unchanged.

Invalid pixels (outside the depth range, dropped) are NaN in the output. The
random draws come from the caller's ``numpy.random.Generator`` and always
have the image's full size, so a seed fixes the result.
"""
from __future__ import annotations


import numpy as np

from ncgrasp.station.perception.cloud import backproject_image
from ncgrasp.station.perception.config import DepthNoise


def valid_depth(depth: np.ndarray) -> np.ndarray:
    """``depth`` (h, w) [m] with Drake's out-of-range markers (0, inf) replaced by NaN."""
    d = np.array(depth, dtype=np.float64, copy=True)
    d[~np.isfinite(d) | (d <= 0.0)] = np.nan
    return d


def incidence_cosine(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """|cos| of the angle between each pixel's viewing ray and its surface normal.

    Parameters
    ----------
    depth : (h, w) float
        Depth along the optical axis [m], NaN where invalid.
    K : (3, 3) float
        Camera intrinsics.

    Returns
    -------
    (h, w) float in [0, 1]; NaN where the normal is undefined (a neighbour invalid).
    """
    P = backproject_image(depth, K)  # (h, w, 3) in C
    du = np.full_like(P, np.nan)
    dv = np.full_like(P, np.nan)
    du[:, 1:-1] = P[:, 2:] - P[:, :-2]
    dv[1:-1, :] = P[2:, :] - P[:-2, :]
    n = np.cross(du, dv)
    norm_n = np.linalg.norm(n, axis=2)
    norm_p = np.linalg.norm(P, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.abs(np.sum(n * P, axis=2)) / (norm_n * norm_p)
    return np.clip(c, 0.0, 1.0)


def apply_depth_noise(depth: np.ndarray, K: np.ndarray, settings: DepthNoise,
                      rng: np.random.Generator) -> np.ndarray:
    """The noisy depth image (see the module docstring).

    Parameters
    ----------
    depth : (h, w) float
        Ideal depth [m] (Drake's markers 0 / inf allowed).
    K : (3, 3) float
    settings : DepthNoise
    rng : numpy.random.Generator

    Returns
    -------
    (h, w) float64, NaN where invalid or dropped.
    """
    d = valid_depth(depth)
    if settings.model == "none":
        return d
    gauss = rng.standard_normal(d.shape)
    uniform = rng.random(d.shape)
    cos_inc = incidence_cosine(d, K)
    theta = np.degrees(np.arccos(np.nan_to_num(cos_inc, nan=0.0)))
    p_drop = np.clip((theta - settings.grazing_start_deg)
                     / (settings.grazing_full_deg - settings.grazing_start_deg), 0.0, 1.0)
    out = d + settings.sigma_at_1m * d * d * gauss
    out[uniform < p_drop] = np.nan
    return out


def sigma(z: float, settings: DepthNoise) -> float:
    """Standard deviation [m] of the depth noise at depth ``z`` [m]."""
    return 0.0 if settings.model == "none" else settings.sigma_at_1m * z * z


__all__ = ["valid_depth", "incidence_cosine", "apply_depth_noise", "sigma"]
