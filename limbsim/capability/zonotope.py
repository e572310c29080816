"""The torque zonotope of up to 3 dimensions in closed form: facets, vertices and volume.

``Z = {A F : lower <= F <= upper}`` (A (n, K), n <= 3 spanned torque dimensions) is the sum of
the segments ``[lower_k, upper_k] a_k``; its generators are ``w_k = (upper_k - lower_k) a_k``.

- Facets: every normal orthogonal to n - 1 independent generators is a facet normal (the face
  along it contains those generators' segments), with the support
  ``h(d) = sum_k max(lower_k a_k.d, upper_k a_k.d)``; the normals are those of
  :func:`limbsim.sharing.largest_load.candidate_normals`, deduplicated (coplanar generators give one normal
  several times).
- Vertices: the face along ``d`` puts each muscle off the face's plane at the bound its
  generator points to (``upper_k`` if ``a_k.d > 0``), and the muscles in the plane at the
  vertices of their own zonogon (a parallelogram for two): each vertex of Z is a vertex of its
  faces, so the faces' vertices, merged, are Z's.
- Volume: ``sum over n-subsets of generators |det(w_i, ..)|`` (the zonotope's tiling by
  parallelepipeds; McMullen 1971).
"""

from __future__ import annotations

import itertools

import numpy as np

from limbsim.sharing.largest_load import candidate_normals  # the facet normals the largest load uses

__all__ = ["facet_normals", "support", "vertices", "volume"]

IN_PLANE_RTOL = 1e-9
"""A generator with ``|a_k.d| <= IN_PLANE_RTOL |a_k|`` lies in the face along ``d``: the normals
come from cross products of the generators, so the two that made ``d`` are at round-off
(~1e-16) from it, and physiological moment arms of different muscles are not within 1e-9 rad of
a common plane unless they are exactly in it (muscles crossing the same two joints only)."""

_NORMAL_DECIMALS = 9  # unit normals equal to this many decimals are one facet's
_ANGLE_ATOL = 1e-12  # rad: two generator directions in a plane closer than this are parallel


def facet_normals(arms: np.ndarray) -> np.ndarray:
    """(C, n) distinct outward unit facet normals of the zonotope with generator directions
    ``arms`` (n, k) (columns: the generators' moment arms, none zero)."""
    d = candidate_normals(arms[None])[0]
    d = d[np.any(d != 0.0, axis=1)]
    # Coplanar generators give one normal many times, equal to round-off (~1e-16): one each.
    # (Two copies straddling a rounding boundary would stay two: a repeated half-space, harmless.)
    _, first = np.unique(np.round(d, _NORMAL_DECIMALS), axis=0, return_index=True)
    return d[np.sort(first)]


def support(d: np.ndarray, arms: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(C,) support ``h(d) = max {d.z : z in Z}`` of the directions ``d`` (C, n)."""
    proj = d @ arms
    return np.sum(np.maximum(lower * proj, upper * proj), axis=1)


def _zonogon_signs(w: np.ndarray) -> np.ndarray:
    """(M, k) which generators are at their upper end at each vertex of the 2-D zonogon of the
    generators ``w`` (2, k): one vertex per arc between consecutive generator normals."""
    angles = np.arctan2(w[0], -w[1])  # the normal (w1, -w0) rotated: both signs below
    angles = np.sort(np.mod(np.concatenate([angles, angles + np.pi]), 2 * np.pi))
    distinct = angles[np.r_[True, np.diff(angles) > _ANGLE_ATOL]]
    if distinct[-1] - distinct[0] > 2 * np.pi - _ANGLE_ATOL:
        distinct = distinct[:-1]  # the last one wraps onto the first
    mids = (distinct + np.r_[distinct[1:], distinct[0] + 2 * np.pi]) / 2
    c = np.stack([np.cos(mids), np.sin(mids)])
    return (c.T @ w) > 0


def vertices(arms: np.ndarray, lower: np.ndarray, upper: np.ndarray,
             normals: np.ndarray) -> np.ndarray:
    """(V, n) vertices of Z (not merged: a vertex appears once per face it is on), n <= 3.

    Args:
        arms: (n, K) columns ``a_k``; lower, upper (K,) with ``lower < upper`` where ``a_k != 0``
            (the generators); other columns are fixed at ``lower``.
        normals: (C, n) its facet normals (:func:`facet_normals` of the generators).
    """
    n = arms.shape[0]
    col_norm = np.linalg.norm(arms, axis=0)
    gen = (upper > lower) & (col_norm > 0)
    fixed = arms[:, ~gen] @ lower[~gen]
    a, lo, up = arms[:, gen], lower[gen], upper[gen]
    width = a * (up - lo)
    if n == 1:
        return fixed + np.array([[np.sum(np.minimum(lo * a, up * a))],
                                 [np.sum(np.maximum(lo * a, up * a))]])
    if n == 2:
        signs = _zonogon_signs(a)
        return fixed + np.where(signs, up, lo) @ a.T
    proj = normals @ a  # (C, k)
    in_plane = np.abs(proj) <= IN_PLANE_RTOL * np.linalg.norm(a, axis=0)
    base = np.where(proj > 0, up, lo)
    base[in_plane] = np.broadcast_to(lo, base.shape)[in_plane]  # in the face: added below
    count = np.sum(in_plane, axis=1)
    out = []
    two = count == 2
    if np.any(two):
        z0 = fixed + base[two] @ a.T  # (C2, 3)
        ij = np.nonzero(in_plane[two])[1].reshape(-1, 2)
        wi, wj = width[:, ij[:, 0]].T, width[:, ij[:, 1]].T
        out += [z0, z0 + wi, z0 + wj, z0 + wi + wj]
    for row in np.flatnonzero(~two):
        idx = np.flatnonzero(in_plane[row])
        z0 = fixed + base[row] @ a.T
        if idx.size == 0:  # a normal of nearly parallel generators: only its base point
            out.append(z0[None])
            continue
        _, _, vt = np.linalg.svd(normals[row][None])
        plane = vt[1:]  # (2, 3) orthonormal basis of the face's plane
        signs = _zonogon_signs(plane @ a[:, idx])
        out.append(z0 + signs.astype(float) @ width[:, idx].T)
    return np.vstack(out)


def volume(arms: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Volume of Z in its n <= 3 dimensions [(N·m)^n]: the sum of ``|det|`` of the
    n-subsets of generators."""
    n = arms.shape[0]
    w = arms * (upper - lower)
    w = w[:, np.any(w != 0, axis=0)]
    k = w.shape[1]
    if n == 1:
        return float(np.sum(np.abs(w)))
    if k < n:
        return 0.0
    if n == 2:
        i, j = np.triu_indices(k, 1)
        return float(np.sum(np.abs(w[0, i] * w[1, j] - w[1, i] * w[0, j])))
    pairs = np.array(list(itertools.combinations(range(k), 2)))
    cross = np.cross(w[:, pairs[:, 0]].T, w[:, pairs[:, 1]].T)  # (P, 3)
    dets = np.abs(cross @ w)  # (P, k): |det(w_i, w_j, w_m)|
    later = np.arange(k)[None, :] > pairs[:, 1:2]
    return float(np.sum(dets[later]))
