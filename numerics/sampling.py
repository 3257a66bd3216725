"""Drawing splits in blocks: the pool of a law, and the children's directions.

Both Monte Carlo engines draw their splits here.  :func:`draw_pool` asks the law for
``n`` pairs of angles and turns them into everything a split needs (cosines, sines, force
weights, orientation of the split plane); :func:`child_dirs` (compiled, called from
inside both engines' kernels) turns one draw into the children's unit directions.

Pool rows (:data:`POOL_ROWS`): cos and sin of theta_1, cos and sin of theta_2, the force
weights f_1/f and f_2/f, and the orientation: in 2-D the mirror side (+1 or -1) and 0, in
3-D the cosine and sine of a uniform azimuth around the incoming direction.
"""
from __future__ import annotations

import numpy as np

from .jit import kernel

__all__ = ["C1", "C2", "ORIENT", "POOL_ROWS", "S1", "S2", "W1", "W2", "child_dirs", "children",
           "draw_pool"]

#: names of the pool's rows, in order
POOL_ROWS = ("cos1", "sin1", "cos2", "sin2", "weight1", "weight2", "orient_cos", "orient_sin")
C1, S1, C2, S2, W1, W2, ORIENT, ORIENT_SIN = range(8)


def draw_pool(law, rng: np.random.Generator, n: int, theta_max: float, dim: int) -> np.ndarray:
    """``n`` independent splits of ``law``, shape (8, n) (rows: :data:`POOL_ROWS`).

    In 2-D the mirror side keeps the law isotropic whatever its asymmetry; it is always +1
    for a law that is unchanged by swapping the children (mirroring leaves it unchanged).
    """
    th1, th2 = law.sample_angles(rng, n, theta_max, dim)
    same = th2 is th1
    out = np.empty((8, n))  # one contiguous row per quantity, written in place
    # cos and sin from t = tan(theta/2): numpy's tan is vectorized, its sin and cos are not
    np.tan(np.multiply(th1, 0.5, out=out[C1]), out=out[C1])
    if not same:
        np.tan(np.multiply(th2, 0.5, out=out[C2]), out=out[C2])
    if dim != 2:
        np.tan(np.multiply(np.pi, rng.random(n, out=out[ORIENT]) - 0.5, out=out[ORIENT]), out=out[ORIENT])
    elif law.exchangeable:
        out[ORIENT] = 0.0
    else:
        rng.random(n, out=out[ORIENT])
    _trig_rows(out, same, dim == 2)
    out[W1], out[W2] = law.weights_trig(out[C1], out[S1], out[C2], out[S2])
    return out


@kernel
def _trig_rows(out, same, planar):  # pragma: no cover - compiled
    """Turn the rows of t = tan(theta/2) into cos theta = (1 - t^2)/(1 + t^2) and
    sin theta = 2t/(1 + t^2) (within 2.3e-16 of numpy's cos and sin), and in 2-D the
    uniform of the orientation row into the mirror side (+1 where it is <= 1/2)."""
    for i in range(out.shape[1]):
        t = out[C1, i]
        d = 1.0 / (1.0 + t * t)
        out[C1, i], out[S1, i] = (1.0 - t * t) * d, 2.0 * t * d
        if same:
            out[C2, i], out[S2, i] = out[C1, i], out[S1, i]
        else:
            t = out[C2, i]
            d = 1.0 / (1.0 + t * t)
            out[C2, i], out[S2, i] = (1.0 - t * t) * d, 2.0 * t * d
        if planar:
            out[ORIENT, i] = 1.0 if out[ORIENT, i] <= 0.5 else -1.0
            out[ORIENT_SIN, i] = 0.0
        else:
            t = out[ORIENT, i]
            d = 1.0 / (1.0 + t * t)
            out[ORIENT, i], out[ORIENT_SIN, i] = (1.0 - t * t) * d, 2.0 * t * d


@kernel(inline="always")
def child_dirs(nx, ny, nz, pool, i, planar):  # pragma: no cover - compiled
    """The two children's unit directions (ax, ay, az, bx, by, bz) of the incoming unit
    direction (nx, ny, nz) for draw ``i`` of a pool.  ``planar``: the 2-D case, directions
    in the x-z plane (ny = 0), the split mirrored by the orientation row."""
    c1, s1, c2, s2 = pool[C1, i], pool[S1, i], pool[C2, i], pool[S2, i]
    if planar:
        px, py, pz = -nz * pool[ORIENT, i], 0.0, nx * pool[ORIENT, i]
    else:
        # an orthonormal basis (e1, e2) of the plane normal to n (Duff et al. 2017); a
        # uniform azimuth makes the result independent of that choice
        sg = 1.0 if nz >= 0 else -1.0
        a = -1.0 / (sg + nz)
        b = nx * ny * a
        cp, sp_ = pool[ORIENT, i], pool[ORIENT_SIN, i]
        px = cp * (1 + sg * nx * nx * a) + sp_ * b
        py = cp * (sg * b) + sp_ * (sg + ny * ny * a)
        pz = cp * (-sg * nx) + sp_ * (-ny)
    return (c1 * nx + s1 * px, c1 * ny + s1 * py, c1 * nz + s1 * pz,
            c2 * nx - s2 * px, c2 * ny - s2 * py, c2 * nz - s2 * pz)


@kernel
def _child_dirs_all(dirs, pool, out):  # pragma: no cover - compiled
    planar = dirs.shape[1] == 2
    for i in range(dirs.shape[0]):
        if planar:
            ax, ay, az, bx, by, bz = child_dirs(dirs[i, 0], 0.0, dirs[i, 1], pool, i, True)
            out[i, 0, 0], out[i, 0, 1], out[i, 1, 0], out[i, 1, 1] = ax, az, bx, bz
        else:
            ax, ay, az, bx, by, bz = child_dirs(dirs[i, 0], dirs[i, 1], dirs[i, 2], pool, i, False)
            out[i, 0, 0], out[i, 0, 1], out[i, 0, 2] = ax, ay, az
            out[i, 1, 0], out[i, 1, 1], out[i, 1, 2] = bx, by, bz


def children(law, rng: np.random.Generator, dirs: np.ndarray, theta_max: float,
             dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Draw the two children of a batch of chains.

    Parameters
    ----------
    law : SplitLaw
    rng : numpy Generator
    dirs : array (n, dim)
        Unit directions of the incoming chains.
    theta_max : float, radians in [0, pi/2]
    dim : 2 or 3

    Returns
    -------
    weights : array (n, 2)
        Child force / parent force (from force balance).
    child_dirs : array (n, 2, dim)
        Unit directions of the children.
    """
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3 for sampling, got {dim}")
    pool = draw_pool(law, rng, dirs.shape[0], theta_max, dim)
    kids = np.empty((dirs.shape[0], 2, dim))
    _child_dirs_all(np.ascontiguousarray(dirs, dtype=float), pool, kids)
    return pool[W1:W2 + 1].T.copy(), kids
