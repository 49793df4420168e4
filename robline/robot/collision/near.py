"""The bounds' two kinds of pairs, each over a batch of paths (`robline.robot.collision.sweep`).

`near_static`: a moving body against a static one. Per block, each moving body in
use as a box (its capsule at the block's middle sample, grown by how far it can
move in the block); the static boxes it meets found by a sweep along x over every
static box the batch's snapshots hold (the few `LARGE` ones by each path's swept box
first, then its blocks); then the coarse sphere, then the fine spheres, against the
static body's oriented box, at the block and then at each of its samples.

`near_moving`: two moving bodies. The pairs proven apart over the joint limits
(`Bodies.never`) left out; the others by their capsules at each block's middle
sample grown as above, then at each sample of the blocks that do not clear.

Each returns the (path, sample in the batch, pair) it cannot clear; everything
else is certified farther apart than the threshold. Units [m].
"""

from __future__ import annotations

import numpy as np

from robline.robot.collision.batch import Batch, ragged
from robline.robot.collision.bodies import Bodies
from robline.robot.collision.bounds import capsule_capsule, sphere_box

__all__ = ["LARGE", "near_moving", "near_static"]

#: a static body wider than this [m] in x or y is tested against every block (the table, the
#: boards); the others are found by a sweep along x
LARGE = 0.1


def near_static(
    sw: Bodies, b: Batch, threshold: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(path, sample in the batch, pair) of the (moving, static) pairs not cleared.

    Per block of samples, each moving geometry in use: its capsule at the block's middle
    sample, grown by how far it can move in the block, as a box; the static bodies whose
    boxes it meets found by a sweep along x over every static box the batch's snapshots
    hold (the few large ones by each path's swept box first, `_large`), so the work grows
    with the blocks and the bodies near each, not with blocks times bodies."""
    empty = np.zeros(0, dtype=int)
    nsnap = len(b.snaps)
    Ck, Rk, tk = sw.centres(b, b.keys)  # (3, G, B)
    kb = b.sid[b.block_path]  # each block's snapshot
    # growth: the largest lever any snapshot gives a body (a held part's differs) - larger
    # grows more, still certified - in one product for all blocks
    rk = b.stack("r")[kb].T + b.stack("rho").max(axis=0) @ b.delta
    used = b.stack("enabled")[:, sw.moving][kb].T  # (G, B)
    gq, bq = np.nonzero(used)
    # each query's box: its capsule's segment at the keyframe, grown by its radius, by how
    # far it can move in the block and by the threshold (tighter than the coarse sphere's
    # for a long thin body: a tool, a link)
    seg_lo, seg_hi = sw.segments(b, Rk, tk, b.keys)  # (3, G, B)
    grow = b.stack("cap_r")[kb].T + b.stack("cap_rho").max(axis=0) @ b.delta
    r = grow[gq, bq] + threshold
    qlo, qhi = seg_lo[:, gq, bq] - r, seg_hi[:, gq, bq] + r
    # every distinct static box over the snapshots: (static row, first, last snapshot)
    slo, shi = b.stack("slo"), b.stack("shi")  # (nsnap, 3, S)
    same = np.ones((nsnap, slo.shape[2]), dtype=bool)
    same[0] = False
    if nsnap > 1:
        same[1:] = np.all((slo[1:] == slo[:-1]) & (shi[1:] == shi[:-1]), axis=1)
    vk, vs = np.nonzero(~same)  # a version starts at snapshot vk for static row vs
    order = np.lexsort((vk, vs))
    vk, vs = vk[order], vs[order]
    last = np.r_[vk[1:] - 1, 0]
    last[np.r_[vs[1:] != vs[:-1], True]] = nsnap - 1
    vlo, vhi = slo[vk, :, vs].T, shi[vk, :, vs].T  # (3, V)
    big = np.any(vhi[:2] - vlo[:2] > LARGE, axis=0)
    # candidate (query, version): the large ones per path first, then in its blocks; the
    # small ones swept along x
    qi, vi = [], []
    bigv = np.flatnonzero(big)
    if len(bigv):
        q2, v2 = _large(sw, b, Ck, rk, used, bigv, (vk, vs, last, vlo, vhi), threshold)
        qi.append(q2)
        vi.append(v2)
    small = np.flatnonzero(~big)
    if len(small):  # the queries that reach the small bodies' hull, swept along x
        ulo, uhi = vlo[:, small].min(axis=1), vhi[:, small].max(axis=1)
        reach = np.flatnonzero(np.all((qlo <= uhi[:, None]) & (qhi >= ulo[:, None]), axis=0))
        small = small[np.argsort(vlo[0, small])]
        xs, width = vlo[0, small], float((vhi[0, small] - vlo[0, small]).max())
        a0 = np.searchsorted(xs, qlo[0, reach] - width, "left")
        a1 = np.searchsorted(xs, qhi[0, reach], "right")
        q2, j = ragged(a0, np.maximum(a1 - a0, 0))
        qi.append(reach[q2])
        vi.append(small[j])
    if not qi:
        return empty, empty, empty
    qv, vv = np.concatenate(qi), np.concatenate(vi)
    kq = kb[bq[qv]]
    meet = np.all((qlo[:, qv] <= vhi[:, vv]) & (qhi[:, qv] >= vlo[:, vv]), axis=0)
    meet &= (vk[vv] <= kq) & (kq <= last[vv])  # that box is the static's at this snapshot
    qv, vv, kq = qv[meet], vv[meet], kq[meet]
    g, srow, blk = gq[qv], vs[vv], bq[qv]
    pair = sw.pair_of[sw.moving[g], sw.static[srow]]
    path = b.block_path[blk]
    ok = pair >= 0
    ok[ok] = b.stack("on")[kq[ok], pair[ok]] & ~b.ignores(path[ok], pair[ok])
    g, srow, blk, kq, pair, path = g[ok], srow[ok], blk[ok], kq[ok], pair[ok], path[ok]
    if not len(g):
        return empty, empty, empty
    so, sR, sh = b.stack("so"), b.stack("sR"), b.stack("sh")
    boxes = so[kq, :, srow].T, sR[kq, :, :, srow].transpose(1, 2, 0), sh[kq, :, srow].T
    close = sphere_box(Ck[:, g, blk], rk[g, blk], *boxes) <= threshold
    # where the coarse sphere does not clear it, the fine spheres grown as much
    grow = rk[g, blk] - b.stack("r")[kq, g]
    close[close] = _fine_close(
        sw,
        b,
        Rk,
        tk,
        blk[close],
        g[close],
        kq[close],
        [x[..., close] for x in boxes],
        grow[close],
        threshold,
    )
    g, srow, blk, kq, pair, path = (
        g[close],
        srow[close],
        blk[close],
        kq[close],
        pair[close],
        path[close],
    )
    if not len(g):
        return empty, empty, empty
    # the samples of the blocks not cleared: coarse sphere, then fine spheres
    e, m = ragged(b.block_starts[blk], b.block_counts[blk])
    samples, inverse = np.unique(m, return_inverse=True)
    C, R, t = sw.centres(b, samples)
    ge, ke, se = g[e], kq[e], srow[e]
    boxes = so[ke, :, se].T, sR[ke, :, :, se].transpose(1, 2, 0), sh[ke, :, se].T
    close = sphere_box(C[:, ge, inverse], b.stack("r")[ke, ge], *boxes) <= threshold
    e, m, inverse = e[close], m[close], inverse[close]
    if not len(e):
        return empty, empty, empty
    near = [x[..., close] for x in boxes]
    keep = _fine_close(sw, b, R, t, inverse, g[e], kq[e], near, np.zeros(len(e)), threshold)
    return path[e[keep]], m[keep], pair[e[keep]]


def _large(
    sw: Bodies,
    b: Batch,
    Ck: np.ndarray,
    rk: np.ndarray,
    used: np.ndarray,
    bigv: np.ndarray,
    versions: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    threshold: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(query, version) of the large static versions `bigv` that a moving geometry's block
    box may meet: (path, geometry, version) by the path's swept box first, then its
    blocks. A query is a nonzero of `used` (G, B), in `np.nonzero`'s order; `versions`:
    each version's first snapshot, static row, last snapshot, box low and high."""
    vk, vs, last, vlo, vhi = versions
    npath, G = len(b.starts), len(sw.moving)
    lo = np.minimum.reduceat(Ck - rk, b.path_block_start, axis=2) - threshold  # (3, G, P)
    hi = np.maximum.reduceat(Ck + rk, b.path_block_start, axis=2) + threshold
    grid = np.meshgrid(np.arange(npath), np.arange(G), bigv, indexing="ij")
    p, g, v = (x.ravel() for x in grid)
    k = b.sid[p]
    pair = sw.pair_of[sw.moving[g], sw.static[vs[v]]]
    ok = (pair >= 0) & (vk[v] <= k) & (k <= last[v])
    p, g, v, k, pair = p[ok], g[ok], v[ok], k[ok], pair[ok]
    ok = b.stack("on")[k, pair] & ~b.ignores(p, pair)
    ok &= np.all((lo[:, g, p] <= vhi[:, v]) & (hi[:, g, p] >= vlo[:, v]), axis=0)
    p, g, v = p[ok], g[ok], v[ok]
    e, blk = ragged(b.path_block_start[p], b.path_blocks[p])
    index = np.full(used.shape, -1)
    index[used] = np.arange(int(used.sum()))  # the query of each (geometry, block)
    q = index[g[e], blk]
    keep = q >= 0
    return q[keep], v[e][keep]


def _fine_close(
    sw: Bodies,
    b: Batch,
    R: np.ndarray,
    t: np.ndarray,
    cols: np.ndarray,
    g: np.ndarray,
    k: np.ndarray,
    boxes: list[np.ndarray],
    grow: np.ndarray,
    threshold: float,
) -> np.ndarray:
    """Per entry: moving geometry row g's fine spheres (as snapshot k places them, each grown
    by `grow` [m]) at the frames' column `cols`, against its box (centres, axes, half sizes
    per entry): True where they do not clear it."""
    so, sR, sh = boxes
    out = np.zeros(len(g), dtype=bool)
    nsnap = len(b.snaps)
    key = g * nsnap + k
    for u in sorted(set(key.tolist())):
        sel = np.flatnonzero(key == u)
        gi, ki = divmod(u, nsnap)
        centres, radii = b.snaps[ki].fine[gi]
        j, c = sw.mjoint[gi], cols[sel]
        F = np.matmul(centres, R[j][:, :, c]) + t[j][:, None, c]  # (3, F, n)
        d = sphere_box(
            F,
            radii[:, None] + grow[sel],
            so[:, None, sel],
            sR[:, :, None, sel],
            sh[:, None, sel],
        )
        out[sel] = (d <= threshold).any(axis=0)
    return out


def near_moving(
    sw: Bodies, b: Batch, threshold: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(path, sample in the batch, pair) of the pairs of two moving geometries not cleared:
    those that cannot meet anywhere in the joint limits (`never`) left out, then capsules
    at the keyframes grown by how far they can move in their block, then per sample."""
    empty = np.zeros(0, dtype=int)
    if not len(sw.mm):
        return empty, empty, empty
    on = b.stack("on")[:, sw.mm]  # (nsnap, Kmm)
    never = np.array(
        [
            [
                sw.never(int(k), sn, threshold) if on[i, j] else True
                for j, k in enumerate(sw.mm.tolist())
            ]
            for i, sn in enumerate(b.snaps)
        ],
        dtype=bool,
    )
    live = on & ~never
    path, j = np.nonzero(live[b.sid])  # (path, mm pair) checked there
    pair = sw.mm[j]
    keep = ~b.ignores(path, pair)
    path, pair = path[keep], pair[keep]
    if not len(pair):
        return empty, empty, empty
    pts, cap = b.stack("points"), b.stack("cap_r")
    grow = b.stack("cap_rho")
    e, blk = ragged(b.path_block_start[path], b.path_blocks[path])
    ra, rb, k = sw.row[sw.pm[pair]][e], sw.row[sw.ps[pair]][e], b.sid[path][e]
    da = np.einsum("mq,qm->m", grow[k, ra], b.delta[:, blk])
    db = np.einsum("mq,qm->m", grow[k, rb], b.delta[:, blk])
    apart = _capsules(
        sw,
        b.Q[b.keys[blk]],
        ra,
        pts[k, ra, 1:],
        cap[k, ra] + da,
        rb,
        pts[k, rb, 1:],
        cap[k, rb] + db,
    )
    e, blk = e[apart <= threshold], blk[apart <= threshold]
    if not len(e):
        return empty, empty, empty
    f, m = ragged(b.block_starts[blk], b.block_counts[blk])
    e = e[f]
    ra, rb, k = sw.row[sw.pm[pair]][e], sw.row[sw.ps[pair]][e], b.sid[path][e]
    apart = _capsules(sw, b.Q[m], ra, pts[k, ra, 1:], cap[k, ra], rb, pts[k, rb, 1:], cap[k, rb])
    close = apart <= threshold
    return path[e[close]], m[close], pair[e[close]]


def _capsules(
    sw: Bodies,
    Q: np.ndarray,
    ra: np.ndarray,
    ends_a: np.ndarray,
    radius_a: np.ndarray,
    rb: np.ndarray,
    ends_b: np.ndarray,
    radius_b: np.ndarray,
) -> np.ndarray:
    """Lower bound [m] on the distance of the capsules of moving rows ra and rb (their ends
    in their joints' frames (M, 2, 3), radii (M,)) at configurations Q (M, nq)."""
    R, t = sw.frames.frames(Q)
    a0, a1 = _ends(sw, R, t, ra, ends_a)
    b0, b1 = _ends(sw, R, t, rb, ends_b)
    return capsule_capsule(a0, a1, radius_a, b0, b1, radius_b)


def _ends(
    sw: Bodies, R: np.ndarray, t: np.ndarray, rows: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The capsule ends (3, M) of moving geometries `rows` at frames R (J, 3, 3, M),
    t (J, 3, M), their ends in their joints' frames `points` (M, 2, 3)."""
    j, n = sw.mjoint[rows], np.arange(len(rows))
    Rm, tm = R[j, :, :, n], t[j, :, n]  # (M, 3, 3), (M, 3)
    e0 = np.einsum("mij,mj->im", Rm, points[:, 0]) + tm.T
    e1 = np.einsum("mij,mj->im", Rm, points[:, 1]) + tm.T
    return e0, e1
