"""Splitting touching stones at their necks (distance-transform peaks, power partition)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ['split_touching']


def split_touching(agg: np.ndarray, min_radius_px: float = 2.0, neck_ratio: float = 0.7) -> np.ndarray:
    """Split touching particles of a boolean mask; returns a new mask in which
    one-pixel split lines are cleared.

    Every maximum of the distance map at least ``min_radius_px`` deep starts a lobe.
    Lowering a level through the distance map, two lobes meet at the neck between
    them (the highest level at which they connect is the neck's half-width); they
    are merged unless that neck is narrower than ``neck_ratio`` times the smaller of
    their two inscribed radii (a marker-controlled watershed with the "dynamics"
    criterion). The pixels are then shared among the lobes by a power diagram of
    their maxima (distance squared minus depth squared), which puts the cut between
    two overlapping disks exactly on their common chord. Two disks that overlap a
    little are split; an elongated stone, whose distance ridge has no narrow neck,
    is not.
    """
    import cv2

    agg = np.asarray(agg, dtype=bool)
    a8 = agg.astype(np.uint8)
    dist = cv2.distanceTransform(a8, cv2.DIST_L2, 5)
    dil = cv2.dilate(dist, np.ones((3, 3), np.uint8))
    peaks = agg & (dist >= dil - 1e-6) & (dist >= min_radius_px)
    out = agg.copy()
    n_c, comp, stats, _ = cv2.connectedComponentsWithStats(a8, connectivity=4)
    n_pk, pk_lab = cv2.connectedComponents(peaks.astype(np.uint8), connectivity=8)
    if n_pk <= 2:
        return out
    # particles with two or more separate maxima are the only candidates
    seen: dict[int, set[int]] = {}
    for c, pk in zip(comp[peaks].tolist(), pk_lab[peaks].tolist()):
        seen.setdefault(c, set()).add(pk)
    for c, pks in seen.items():
        if len(pks) < 2:
            continue
        x, y, w, h, _ = stats[c]
        mask = comp[y:y + h, x:x + w] == c
        d = np.where(mask, dist[y:y + h, x:x + w], 0.0)
        pl = np.where(mask, pk_lab[y:y + h, x:x + w], 0)
        groups = _merge_lobes(d, pl, sorted(pks), neck_ratio)
        if len(set(groups.values())) < 2:
            continue
        lobe = _power_partition(d, pl, groups, mask)
        cut = np.zeros_like(mask)
        cut[:, :-1] |= mask[:, :-1] & mask[:, 1:] & (lobe[:, :-1] != lobe[:, 1:])
        cut[:-1, :] |= mask[:-1, :] & mask[1:, :] & (lobe[:-1, :] != lobe[1:, :])
        # crumbs left between cut lines join the line
        kept = (mask & ~cut).astype(np.uint8)
        n_k, lab_k, st_k, _ = cv2.connectedComponentsWithStats(kept, connectivity=4)
        crumbs = st_k[:, cv2.CC_STAT_AREA] < max(4.0, math.pi * min_radius_px ** 2)
        crumbs[0] = False
        if crumbs.any():
            cut |= crumbs[lab_k]
        out[y:y + h, x:x + w] &= ~cut
    return out



def _merge_lobes(d: np.ndarray, pl: np.ndarray, pks: list[int], neck_ratio: float) -> dict[int, int]:
    """Group the maxima ``pks`` (ids in ``pl``) of one particle's distance map ``d``:
    sweep the level down and merge two groups when they first connect at a level of
    at least ``neck_ratio`` times the shallower group's depth. Returns id -> group."""
    import cv2

    depth = {}
    where = {}
    for pk in pks:
        ys, xs = np.nonzero(pl == pk)
        depth[pk] = float(d[ys, xs].max())
        where[pk] = (int(ys[0]), int(xs[0]))
    parent = {pk: pk for pk in pks}
    gdepth = dict(depth)
    apart: set[tuple[int, int]] = set()

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    top = max(depth.values())
    levels = np.arange(np.floor(top * 2) / 2, 0.49, -0.5)
    for lev in levels:
        active = [pk for pk in pks if depth[pk] >= lev]
        if len(active) < 2:
            continue
        _, lab = cv2.connectedComponents((d >= lev).astype(np.uint8), connectivity=4)
        by_comp: dict[int, list[int]] = {}
        for pk in active:
            by_comp.setdefault(int(lab[where[pk]]), []).append(pk)
        for members in by_comp.values():
            roots = sorted({find(pk) for pk in members}, key=lambda r: -gdepth[r])
            for r in roots[1:]:
                a, b = find(roots[0]), find(r)
                if a == b or (min(a, b), max(a, b)) in apart:
                    continue
                if lev >= neck_ratio * min(gdepth[a], gdepth[b]):
                    parent[b] = a
                    gdepth[a] = max(gdepth[a], gdepth[b])
                else:
                    apart.add((min(a, b), max(a, b)))
        if len({find(pk) for pk in pks}) == 1:
            break
    return {pk: find(pk) for pk in pks}



def _power_partition(d: np.ndarray, pl: np.ndarray, groups: dict[int, int], mask: np.ndarray) -> np.ndarray:
    """Label each pixel of ``mask`` with the group whose maxima minimise
    ``|x - p|^2 - depth(p)^2`` (a power diagram)."""
    h, w = mask.shape
    yy, xx = np.mgrid[0:h, 0:w]
    best = np.full((h, w), np.inf)
    lobe = np.zeros((h, w), np.int64)
    for pk, g in groups.items():
        ys, xs = np.nonzero(pl == pk)
        if len(ys) > 16:  # a ridge plateau: a few of its pixels suffice
            sel = np.linspace(0, len(ys) - 1, 16).astype(int)
            ys, xs = ys[sel], xs[sel]
        for py, px in zip(ys.tolist(), xs.tolist()):
            pw = (yy - py) ** 2 + (xx - px) ** 2 - float(d[py, px]) ** 2
            better = pw < best
            best[better] = pw[better]
            lobe[better] = g
    return np.where(mask, lobe, 0)
