"""Closed-loop runs, apex to apex: a policy picks u each stride and the apex map moves on.

The map is the discrete system of the result, ``q+ = A q + B u + c`` (Equation 2 for the
hopper), evaluated in double precision.  Optional uniform noise on each new apex state
models the imperfect anchoring of the apex map seen in Figures 4 and 5 of the paper.

Policies:

``navreach``
    The robust choice of :func:`navreach.control.robust_control`.
``max-accel``, ``max-decel``
    The largest or smallest control of U every stride, whatever the state (the paper's
    comparison in Figures 1 and 6); scalar controls only.
``relation-random``
    A control drawn at random from Theorem 1's relation ``U_{q,k}`` every stride (an
    interval chosen with probability proportional to its length, then a uniform point in
    it; for vector controls a random convex combination of the vertices of a randomly
    chosen polytope), so that a user can see that every choice in the relation succeeds.
    Draws whose next state would lie within ``RELATION_INSET`` of the boundary of R_{k-1}
    are drawn again (up to 64 draws a stride, then the robust choice is taken): in exact
    arithmetic every control of the relation would do, but in floating point a state
    pushed into the rounding layer of the sets stride after stride (which a random choice
    does, a factor at a time, in the narrow funnels of the hopper) can end up outside
    them.  See :mod:`navreach.tolerances`.

Outcomes: each stride the current apex state is classified (:func:`navreach.query.classify_state`)
and the run stops with ``goal`` (in G), ``obstacle`` (in O) or ``outside`` (not in D).  A
``lost`` state (in D but in none of G, O, R_1 .. R_K) stops the set-based policies
(``navreach``, ``relation-random``) with ``lost``: Theorem 1 allows any u there, but the
task cannot be completed within K steps.  The constant policies do not look at the sets
and go on through lost states.  A run that reaches the stride limit ends with
``max-strides``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .control import boundary_distance, choose_control
from .files import atomic_output
from .errors import QueryError
from .geometry import FLOAT, Polytope
from .query import classify_state, control_relation
from .result import ReachResult
from .tolerances import RELATION_INSET

__all__ = ["Run", "Stride", "simulate", "write_run", "POLICIES", "OUTCOMES"]

#: The policies :func:`simulate` knows.
POLICIES = ("navreach", "max-accel", "max-decel", "relation-random")

#: The ways a run can end.
OUTCOMES = ("goal", "obstacle", "lost", "outside", "max-strides")

#: Policies that read the sets, and stop in a lost state.
_SET_POLICIES = ("navreach", "relation-random")


@dataclass(frozen=True)
class Stride:
    """One apex state of a run and what the policy did there.

    Attributes
    ----------
    index
        The stride number, 0 for the start state.
    state
        The apex state.
    region
        Its region (see :data:`navreach.query.REGIONS`).
    steps
        ``min J_q`` (0 in G, None where it is not defined).
    u
        The control applied from this state (None at the last state of the run).
    margin
        For policy ``navreach``: the margin of the chosen u (see
        :class:`~navreach.control.ControlChoice`); None otherwise.
    """

    index: int
    state: tuple[float, ...]
    region: str
    steps: int | None
    u: Any = None
    margin: float | None = None


@dataclass(frozen=True)
class Run:
    """A closed-loop run.

    Attributes
    ----------
    policy
        The policy that chose u.
    start
        The start state.
    records
        Every apex state visited, the start included, with its region and control.
    outcome
        One of :data:`OUTCOMES`.
    """

    policy: str
    start: tuple[float, ...]
    records: tuple[Stride, ...]
    outcome: str

    @property
    def apex_states(self) -> list[list[float]]:
        """The apex states, the start first (one more than there are controls)."""
        return [list(s.state) for s in self.records]

    @property
    def controls(self) -> list[Any]:
        """The control applied at each stride."""
        return [s.u for s in self.records[:-1]]

    @property
    def regions(self) -> list[str]:
        """The region of each apex state."""
        return [s.region for s in self.records]

    @property
    def steps_to_go(self) -> list[int | None]:
        """``min J_q`` of each apex state."""
        return [s.steps for s in self.records]

    @property
    def strides(self) -> int:
        """The number of strides taken (controls applied)."""
        return len(self.records) - 1

    def to_json(self) -> dict:
        """``{"policy", "start", "apex_states", "controls", "outcome", "strides"}``."""
        return {
            "policy": self.policy,
            "start": list(self.start),
            "apex_states": self.apex_states,
            "controls": self.controls,
            "outcome": self.outcome,
            "strides": self.strides,
        }


def simulate(
    result: ReachResult,
    start: Sequence[float],
    policy: str = "navreach",
    steps: int | None = None,
    noise: Sequence[float] | None = None,
    seed: int = 0,
    on_stride: Callable[[Stride], None] | None = None,
) -> Run:
    """Run the closed loop from *start* until an outcome (see the module docstring).

    Parameters
    ----------
    result
        The computed sets and the system.
    start
        The start apex state, one number per state component.
    policy
        One of :data:`POLICIES`.
    steps
        The largest number of strides; default ``K + 10``.
    noise
        Half-widths, one per state component: after each stride every component gets an
        independent uniform perturbation in ``[-noise_i, noise_i]``.  None for none.
    seed
        Seeds the noise and the ``relation-random`` draws, so that runs repeat.
    on_stride
        Called with each :class:`Stride` as soon as it is known (its ``u`` filled in).

    Raises
    ------
    QueryError
        For a start or noise with the wrong number of components or a non-finite one, a
        negative noise, an unknown policy, a constant policy with a vector control, a
        negative stride limit or a seed that is not an integer >= 0.
    """
    pb = result.problem
    n = pb.system.n
    names = " ".join(result.scenario.state_names)
    q = _vector(start, n, f"a start state has {n} numbers ({names})", "start state components must be finite numbers")
    amplitude = None
    if noise is not None:
        amplitude = _vector(noise, n, f"the noise has {n} numbers ({names})", "noise half-widths must be finite numbers")
        if np.any(amplitude < 0):
            raise QueryError("noise half-widths must not be negative")
        if not np.any(amplitude > 0):
            amplitude = None
    if policy not in POLICIES:
        raise QueryError(f"unknown policy {policy!r}; expected one of: {', '.join(POLICIES)}")
    if policy in ("max-accel", "max-decel") and pb.system.m != 1:
        raise QueryError(f"policy {policy} needs a scalar control; this scenario has {pb.system.m}")
    limit = result.sets.K + 10 if steps is None else steps
    if limit < 0:
        raise QueryError(f"the stride limit must be >= 0, got {limit}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise QueryError(f"the seed must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    system = pb.system.to(FLOAT)
    ulo, uhi = _u_range(result)
    strides: list[Stride] = []
    outcome = "max-strides"
    state = q
    for index in range(limit + 1):
        region, k = classify_state(result, state.tolist())
        here = tuple(float(v) for v in state)
        stop = region in ("goal", "obstacle", "outside") or (region == "lost" and policy in _SET_POLICIES)
        if stop or index == limit:
            outcome = region if stop else "max-strides"
            strides.append(Stride(index, here, region, k))
            if on_stride is not None:
                on_stride(strides[-1])
            break
        margin = None
        if policy == "max-accel":
            u: Any = uhi
        elif policy == "max-decel":
            u = ulo
        else:
            assert k is not None
            relation = control_relation(result, here, k)
            if policy == "navreach":
                choice = choose_control(result, here, k, relation)
                u, margin = choice.u, choice.margin
            else:
                u = _random_control(result, here, k, relation, rng)
        strides.append(Stride(index, here, region, k, u, margin))
        if on_stride is not None:
            on_stride(strides[-1])
        u_vec = np.atleast_1d(np.asarray(u, dtype=np.float64))
        state = system.step(state, u_vec).astype(np.float64)
        if amplitude is not None:
            state = state + rng.uniform(-amplitude, amplitude)
    return Run(policy, tuple(float(v) for v in q), tuple(strides), outcome)


def _vector(values: Sequence[float], n: int, count_message: str, finite_message: str) -> np.ndarray:
    try:
        out = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise QueryError(f"{finite_message}; got {values!r}") from None
    if out.shape != (n,):
        raise QueryError(f"{count_message}; got {out.size}")
    if not np.all(np.isfinite(out)):
        raise QueryError(finite_message)
    return out


def _u_range(result: ReachResult) -> tuple[Any, Any]:
    """``(u_min, u_max)`` of a scalar U, as floats (None, None for a vector control)."""
    if result.problem.system.m != 1:
        return None, None
    V = result.problem.controls.vertices.astype(np.float64)
    return float(V.min()), float(V.max())


#: How many controls relation-random draws at once before it falls back to the robust choice.
_DRAWS = 64


def _random_control(result: ReachResult, q: tuple[float, ...], k: int, relation: list, rng: np.random.Generator) -> Any:
    """A random control of the relation, away from its rounding layer (see the module docstring)."""
    if not relation:
        raise QueryError(f"no control maps {list(q)} into R_{k - 1}: it lies on the boundary of R_{k} within rounding")
    pb = result.problem
    if pb.system.m == 1:
        lengths = np.array([hi - lo for lo, hi in relation], dtype=np.float64)
        p = lengths / lengths.sum() if lengths.sum() > 0 else None
        which = rng.choice(len(relation), size=_DRAWS, p=p)
        ends = np.array(relation, dtype=np.float64)[which]
        draws = ends[:, 0] + rng.uniform(size=_DRAWS) * (ends[:, 1] - ends[:, 0])
        controls = draws[:, None]
    else:
        controls = np.empty((_DRAWS, pb.system.m))
        vertices = [Polytope(p["A"], p["b"], FLOAT).vertices.astype(np.float64) for p in relation]
        for i, which in enumerate(rng.integers(len(relation), size=_DRAWS)):
            V = vertices[which]
            controls[i] = rng.dirichlet(np.ones(len(V))) @ V
    system = pb.system.to(FLOAT)
    nxt = system.step(np.tile(np.asarray(q, dtype=np.float64), (_DRAWS, 1)), controls)
    inside = np.flatnonzero(boundary_distance(result, k - 1, nxt) >= RELATION_INSET)
    if len(inside) == 0:
        return choose_control(result, q, k, relation).u
    u = controls[inside[0]]
    return float(u[0]) if pb.system.m == 1 else tuple(float(v) for v in u)


def write_run(run: Run, path: str | os.PathLike[str]) -> None:
    """Write ``run.to_json()`` to *path* as JSON, atomically.

    The text goes to a new temporary file in the same folder (mode 0o666 filtered by the
    umask, as a plain new file), which is renamed to *path* once complete: on failure no
    file appears at *path* and a file already there is left as it was.

    Raises
    ------
    NavreachError
        When the folder does not exist or the file cannot be written.
    """
    text = json.dumps(run.to_json(), allow_nan=False) + "\n"
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
