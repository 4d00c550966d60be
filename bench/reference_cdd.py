"""Plain pycddlib reference of the reachable-set recursion, for the n-dimensional bench rows.

The same recursion as navreach (``R_0 = G``, ``R_{k+1} = Pre(R_k, U) n D \\ (O u G)``,
``P_k = R_k \\ (R_0 u ... u R_{k-1})``) written the way a user of pycddlib would write it in
fifty lines, in floats, with nothing of navreach:

* ``Pre(T, U) n D`` of a convex piece T: the halfspaces ``H (A q + c) <= h`` of the
  Minkowski sum ``T + (-B U)`` (cdd's halfspace enumeration of the sums of vertices), with
  the rows of D stacked under them;
* region difference ``P \\ (Q_1 u ... u Q_m)`` by the scheme of Baotic (the pieces
  ``P n {a_1 x >= b_1}``, ``P n {a_1 x <= b_1, a_2 x >= b_2}``, ... over the rows of each
  Q that meets P, each kept when an LP finds a ball of radius ``INTERIOR`` inside it);
* overlapping pre-images made disjoint by subtracting the earlier ones;
* every kept piece reduced by cdd's ``matrix_canonicalize`` and its vertices enumerated
  by cdd, once;
* no merging of pieces.

``python bench/reference_cdd.py`` runs the bundled 3-D scenario for K = 3 and prints the
time and the pieces per k.
"""

from __future__ import annotations

import sys
import time
from fractions import Fraction

import cdd
import cdd.gmp
import numpy as np

__all__ = ["compute_reference", "union_volume"]

#: A piece is kept when it holds a Euclidean ball of this radius (navreach's sliver rule
#: uses a cube of this half-width; the difference is far below anything the bench compares).
INTERIOR = 1e-6
#: Rows of cdd's float output with every entry below this are its trivial row ``1 >= 0``.
ZERO = 1e-12

Piece = tuple[np.ndarray, np.ndarray, np.ndarray]  # (A, b, vertices) with A x <= b


def _matrix(A: np.ndarray, b: np.ndarray) -> cdd.Matrix:
    # cdd H matrix is [b, -A] for A x <= b.
    return cdd.matrix_from_array(np.hstack([b[:, None], -A]).tolist(), rep_type=cdd.RepType.INEQUALITY)


def _convert(rows: list[list[float]], rep_type: cdd.RepType, generators: bool) -> np.ndarray:
    """cdd's other representation of *rows*, redone with GMP rationals when float cdd gives
    up (its error message asks for that), as a user of pycddlib would."""
    try:
        poly = cdd.polyhedron_from_matrix(cdd.matrix_from_array(rows, rep_type=rep_type))
        out = cdd.copy_generators(poly) if generators else cdd.copy_inequalities(poly)
        return np.array(out.array, dtype=float).reshape(-1, len(rows[0]))
    except RuntimeError:
        exact = [[Fraction(v) for v in row] for row in rows]
        poly = cdd.gmp.polyhedron_from_matrix(cdd.gmp.matrix_from_array(exact, rep_type=rep_type))
        out = cdd.gmp.copy_generators(poly) if generators else cdd.gmp.copy_inequalities(poly)
        return np.array([[float(v) for v in row] for row in out.array], dtype=float).reshape(-1, len(rows[0]))


def _vertices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    return _convert(np.hstack([b[:, None], -A]).tolist(), cdd.RepType.INEQUALITY, True)[:, 1:]


def _unit(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norms = np.linalg.norm(A, axis=1)
    keep = norms > ZERO
    return A[keep] / norms[keep, None], b[keep] / norms[keep]


def _radius(A: np.ndarray, b: np.ndarray) -> float:
    """Radius of the largest ball in ``A x <= b`` (unit rows), -1 when empty."""
    n = A.shape[1]
    # LP rows [b_i, -a_i, -1] mean b_i - a_i x - t >= 0; t <= 1 keeps it bounded.
    rows = [[bi, *(-a).tolist(), -1.0] for a, bi in zip(A, b)] + [[1.0] + [0.0] * n + [-1.0], [0.0] * (n + 1) + [1.0]]
    lp = cdd.linprog_from_array(rows, obj_type=cdd.LPObjType.MAX)
    cdd.linprog_solve(lp)
    return float(lp.obj_value) if lp.status == cdd.LPStatusType.OPTIMAL else -1.0


def _piece(A: np.ndarray, b: np.ndarray) -> Piece | None:
    """The piece ``A x <= b`` reduced, with its vertices, or None without interior."""
    A, b = _unit(A, b)
    if _radius(A, b) <= INTERIOR:
        return None
    mat = _matrix(A, b)
    try:
        cdd.matrix_canonicalize(mat)
        H = np.array(mat.array)
        A, b = -H[:, 1:], H[:, 0]
    except RuntimeError:
        pass  # float cdd gave up on the redundancy LPs: keep every row
    return A, b, _vertices(A, b)


def _preimage(T: Piece, A: np.ndarray, B: np.ndarray, c: np.ndarray, U: np.ndarray, D: tuple) -> Piece | None:
    pts = (T[2][:, None, :] - (B @ U.T).T[None, :, :]).reshape(-1, A.shape[0])
    # cdd V matrix: [1, v] per point.
    H = _convert(np.hstack([np.ones((len(pts), 1)), pts]).tolist(), cdd.RepType.GENERATOR, False)
    H = H[np.abs(H[:, 1:]).max(axis=1) > ZERO]
    G, g = -H[:, 1:], H[:, 0]
    return _piece(np.vstack([G @ A, D[0]]), np.concatenate([g - G @ c, D[1]]))


def _subtract(P: Piece, others: list[Piece]) -> list[Piece]:
    """``P \\ (u others)`` as interior-disjoint pieces (Baotic's region difference)."""
    todo, out = [(P, 0)], []
    while todo:
        (A, b, V), first = todo.pop()
        for j in range(first, len(others)):
            QA, Qb, _ = others[j]
            if _radius(np.vstack([A, QA]), np.concatenate([b, Qb])) <= INTERIOR:
                continue  # Q misses P
            rows = [i for i in range(len(Qb)) if np.any(QA[i] @ V.T > Qb[i] + ZERO)]
            RA, Rb = A, b
            for i in rows:
                piece = _piece(np.vstack([RA, -QA[i : i + 1]]), np.concatenate([Rb, -Qb[i : i + 1]]))
                if piece is not None:
                    todo.append((piece, j + 1))
                RA, Rb = np.vstack([RA, QA[i : i + 1]]), np.concatenate([Rb, Qb[i : i + 1]])
            break
        else:
            out.append((A, b, V))
    return out


def compute_reference(A, B, c, controls, domain, goal, obstacles, K: int) -> dict[str, list[list[Piece]]]:
    """R_0 .. R_K and P_0 .. P_K as lists of (A, b, vertices) pieces; inputs as (H, h) pairs."""
    A, B, c = (np.asarray(X, dtype=float) for X in (A, B, c))
    U = _vertices(*_unit(np.asarray(controls[0], float), np.asarray(controls[1], float)))
    D = _unit(np.asarray(domain[0], float), np.asarray(domain[1], float))

    def clipped(sets):
        pieces = (_piece(np.vstack([H, D[0]]), np.concatenate([h, D[1]])) for H, h in sets)
        return [p for p in pieces if p is not None]

    G, O = clipped(goal), clipped(obstacles)
    G = [piece for i, p in enumerate(G) for piece in _subtract(p, G[:i])]
    R, P = [G], [G]
    for _ in range(K):
        pres = [p for p in (_preimage(T, A, B, c, U, D) for T in R[-1]) if p is not None]
        Rk: list[Piece] = []
        for i, p in enumerate(pres):
            Rk.extend(_subtract(p, O + G + pres[:i]))
        R.append(Rk)
        earlier = [p for Rj in R[:-1] for p in Rj]
        P.append([piece for p in Rk for piece in _subtract(p, earlier)])
    return {"R": R, "P": P}


def union_volume(pieces: list[Piece]) -> float:
    """The volume of interior-disjoint pieces (scipy's Qhull on each piece's vertices)."""
    from scipy.spatial import ConvexHull

    return float(sum(ConvexHull(V).volume for _, _, V in pieces))


if __name__ == "__main__":
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1] / "src"))
    import navreach

    path = sys.argv[1] if len(sys.argv) > 1 else "scenarios/triple-integrator.yaml"
    K = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    a = navreach.load_scenario(path).affine
    pair = lambda h: (np.array(h.A, float), np.array(h.b, float))  # noqa: E731
    t0 = time.process_time()
    out = compute_reference(a.A, a.B, a.c, pair(a.controls), pair(a.domain), [pair(g) for g in a.goal],
                            [pair(o) for o in a.obstacles], K)
    print(f"{path} K={K}: {time.process_time() - t0:.2f} s CPU; pieces R {[len(r) for r in out['R']]}"
          f" P {[len(p) for p in out['P']]}")
