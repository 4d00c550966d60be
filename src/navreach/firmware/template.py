"""The C templates of the export (``string.Template``: ``${P}`` is the upper-case prefix).

``SOURCE`` takes the concave search (``CONCAVE_SOURCE``, always) and the union search
(``UNION_SOURCE``, only when some target has several pieces) as ``${concave}`` and
``${union}``, so that no unused function or table is emitted.
"""

from string import Template

HEADER = Template('''\
/* ${p}.h: reachable-set controller exported by navreach ${version}.
 *
 * Scenario: ${scenario} (SHA-256 ${sha}); K = ${K}; arithmetic: ${precision}.
 * State: ${units}.  Domain box: ${dom}.
 * Sets: ${sets}.
 *
 * ${p}_control(q, u, steps) classifies the apex state q (outside D, in G, in O, in some
 * R_k with k >= 1, or lost) and picks u.  What *u and *steps hold:
 *   ${P}_REACHABLE   *steps = k = min J_q (1..K); *u maps q into the target of R_k
 *                    (R_{k-1}, or its robust erosion; sound, below).
 *   ${P}_GOAL        *steps = 0;  *u = the control of U closest to 0.
 *   ${P}_OBSTACLE    *steps = -1; *u = the control of U closest to 0 (any u is in U_q).
 *   ${P}_LOST        *steps = -1; *u = the control of U closest to 0.
 *   ${P}_OUTSIDE     *steps = -1; *u = the control of U closest to 0.
 *   ${P}_BAD_INPUT   q, u or steps is NULL, or q has a NaN or infinite component;
 *       whichever of *u and *steps is not NULL is set as for OUTSIDE.
 *
 * Classification: a tree of cells over D's box (${P}_GRID x ${P}_GRID cells, split in
 * four where a cell is costly) lists, per cell, the pieces of D, G, O and R_1..R_K whose
 * boundary crosses the cell and the rows to test, in navreach query's order; the first
 * piece that holds decides.  No other k is tried when the control search fails (LOST).
 *
 * Choice of u, as navreach query: the control of the relation maximizing the margin, the
 * distance (in z = q / metric) of f(q, u) to the boundary of the union target, shared
 * edges of its pieces not counted.  Candidates: the control closest to 0, the ends of
 * the relation's intervals and every local maximum of the margin; of those within
 * ${P}_TIE_TOL of the best, the one closest to 0, then the smaller.  A target of one
 * convex piece (every target of the bundled hopper scenarios): the margin is the smallest
 * row slack, concave in u; a bracketed Newton search (at most ${P}_MAX_ITER passes from
 * the control closest to 0) finds its maximum, and the end of the maximizer set nearest
 * to 0 is the local maximum.  Several pieces (here: targets ${union_targets}): the margin
 * is the smallest distance to the union's boundary segments and non-convex corners; the
 * path f(q, U) is walked through a grid over the target whose cells list the terms that
 * can be nearest there and the pairs that can be nearest together, and every crossing of
 * such a pair where one rises and one falls and both are lowest is a candidate.  The
 * margin of the returned u is within ${P}_CHOICE_TOL of navreach query's
 * (${P}_MARGIN_ERR bounds the float evaluation error of a margin); see docs/firmware.md
 * for what else can differ.
 *
 * Soundness: every row is evaluated only for q in D's box, so that its float rounding
 * error is below 4.01 u_r (|a1| Q1 + |a2| Q2 + |b|) (u_r the unit roundoff, Q the box
 * bounds); the stored right-hand sides of the classification rows are moved by twice that
 * (8 u_r (...), lowered for G and R_k, raised for D and O).  The control rows of a target,
 * scaled to distances, are all lowered by one Delta above their evaluation error (7
 * roundings and the stored coefficients).  A returned REACHABLE u satisfies the lowered
 * rows of a target piece in float, or lies between the ends of the piece's relation
 * interval moved inward by 8 u_r, where every lowered row holds exactly: applied to the
 * exact map it lands in the target.  When the search's choice fails that test the best
 * control that passes is returned; LOST only when none does, i.e. the relation is thinner
 * than the rounding.  A state within ${P}_CLASS_MARGIN (state units) of the boundary of a
 * piece of D, G, O or some R_k, or a reachable one whose best margin is below
 * ${P}_CONTROL_MARGIN, can get another status or steps than navreach query (outside or
 * obstacle for a state just inside D or just outside O, not goal or not reachable for a
 * state just inside G or R_k, LOST when no control passes); no other state can.
 * Stack use: at most ${stack} bytes in the search.  No static data.
 *
 * Tables: ${bytes} bytes; worst case ${rows} rows and ${macs} multiply-adds per call,
 * about ${us} us at 72 MHz (cycle model in the report and docs/firmware.md).
 */
#ifndef ${P}_H
#define ${P}_H

#ifdef __cplusplus
extern "C" {
#endif

#define ${P}_NX 2
#define ${P}_K ${K}
#define ${P}_ROBUST ${robust}      /* 1: the sets are robust to the disturbance W */
#define ${P}_PIECES_PER_K {${pieces_per_k}}
#define ${P}_U_MIN (${ulo})
#define ${P}_U_MAX (${uhi})
#define ${P}_LO_0 (${lo0})
#define ${P}_HI_0 (${hi0})
#define ${P}_LO_1 (${lo1})
#define ${P}_HI_1 (${hi1})
#define ${P}_INV_0 (${inv0})
#define ${P}_INV_1 (${inv1})
#define ${P}_CLASS_MARGIN (${cm})
#define ${P}_CONTROL_MARGIN (${um})
#define ${P}_MARGIN_ERR (${err})
#define ${P}_TIE_TOL (${tie})
#define ${P}_CHOICE_TOL (${ctol})
#define ${P}_TABLE_BYTES ${bytes}

typedef ${real} ${p}_real;

typedef enum {
    ${P}_REACHABLE = 0,
    ${P}_GOAL = 1,
    ${P}_OBSTACLE = 2,
    ${P}_LOST = 3,
    ${P}_OUTSIDE = 4,
    ${P}_BAD_INPUT = 5
} ${p}_status;

${p}_status ${p}_control(const ${p}_real q[${P}_NX], ${p}_real *u, int *steps);

#ifdef __cplusplus
}
#endif

#endif /* ${P}_H */
''')

CONCAVE_SOURCE = Template('''\
/* The concave search, for a target of one convex piece.  With c_j = rho'_j - eta_j . q the
 * margin of u is m(u) = min_j (c_j - g_j u): the distance of f(q, u) to the piece's
 * boundary minus Delta, concave and piecewise linear.  Each pass evaluates m, keeps a
 * bracket [lo, hi] around its maximum (the lowest row rises: the maximum is to the right)
 * and jumps to the crossing of the lowest rising and the lowest falling row (Newton's
 * step on a piecewise-linear function), or halves the bracket when the jump leaves it.
 * Then the choice: u = rest when its margin is within the tie tolerance of the best, else
 * the end of the maximizer set {u : m(u) >= best} on rest's side.  An evaluated margin
 * >= 0 is the soundness check: every row's lowered slack holds in float. */
static int ${p}_concave(unsigned first, unsigned n, const ${p}_real q[${P}_NX], ${p}_real *u_out)
{
    ${p}_real c[${P}_MAX_ROWS], g[${P}_MAX_ROWS];
    ${p}_real lo = ${P}_U_MIN, hi = ${P}_U_MAX, u = ${P}_U_REST, ustar = ${P}_U_REST;
    ${p}_real best = -${P}_BIG, mrest = -${P}_BIG, tn = (${p}_real)0, td = (${p}_real)0, m, pick;
    unsigned j, it, pi = n, pd = n;
    int lo_seen = 0, hi_seen = 0, seen = 0, right;
    for (j = 0; j < n; ++j) {
        const ${p}_real *r = ${p}_crows[${p}_crowidx[first + j]];
        c[j] = r[3] - r[0] * q[0] - r[1] * q[1];
        g[j] = r[2];
    }
    for (it = 0; it < ${P}_MAX_ITER; ++it) {
        ${p}_real mi = ${P}_BIG, md = ${P}_BIG, mf = ${P}_BIG, next;
        unsigned ii = 0, id = 0;
        for (j = 0; j < n; ++j) {
            ${p}_real v = c[j] - g[j] * u;
            if (g[j] < (${p}_real)0) {
                if (v < mi) { mi = v; ii = j; }
            } else if (g[j] > (${p}_real)0) {
                if (v < md) { md = v; id = j; }
            } else if (v < mf) {
                mf = v;
            }
        }
        m = mi < md ? mi : md;
        m = m < mf ? m : mf;
        if (it == 0u) {
            mrest = m;
        }
        if (m > best) {
            best = m;
            ustar = u;
        }
        if (mf <= mi && mf <= md) {
            break;   /* a row independent of u is lowest: u is a maximizer */
        }
        if (ii == pi && id == pd) {
            break;   /* at the crossing of the same two rows again: the maximum */
        }
        if (mi < md) {
            lo = u;  /* a rising row is lowest: the maximum lies to the right */
            lo_seen = 1;
        } else if (md < mi) {
            hi = u;
            hi_seen = 1;
        } else {
            break;   /* the crossing itself */
        }
        if (md == ${P}_BIG) {
            next = hi;  /* no falling row: m rises up to hi */
        } else if (mi == ${P}_BIG) {
            next = lo;
        } else {
            next = (c[ii] - c[id]) / (g[ii] - g[id]);
            pi = ii;
            pd = id;
        }
        /* Beyond the bracket: try its end if that is a bound of U not yet evaluated,
         * else halve the bracket. */
        if (!(next < hi)) {
            next = hi_seen ? lo + (hi - lo) / (${p}_real)2 : hi;
            pi = pd = n;
        } else if (!(next > lo)) {
            next = lo_seen ? lo + (hi - lo) / (${p}_real)2 : lo;
            pi = pd = n;
        }
        if (next == u) {
            break;
        }
        u = next;
    }
    if (best >= (${p}_real)0) {
        ${p}_real tie = best - ${P}_TIE_TOL;
        tie = tie > (${p}_real)0 ? tie : (${p}_real)0;
        if (mrest >= tie) {
            *u_out = ${P}_U_REST;
            return 1;
        }
        /* The end of {u : m(u) >= best} on rest's side: the largest (u* right of rest) or
         * smallest bound (c_j - best) / g_j of the rows rising (falling) there, compared
         * as fractions; clamped between rest and u*, then checked. */
        right = ustar > ${P}_U_REST;
        for (j = 0; j < n; ++j) {
            ${p}_real num = c[j] - best;
            if (right ? g[j] < (${p}_real)0 : g[j] > (${p}_real)0) {
                if (!seen || (right ? num * td > tn * g[j] : num * td < tn * g[j])) {
                    tn = num;
                    td = g[j];
                    seen = 1;
                }
            }
        }
        pick = seen ? tn / td : ustar;
        if (right) {
            pick = pick < ${P}_U_REST ? ${P}_U_REST : (pick > ustar ? ustar : pick);
        } else {
            pick = pick > ${P}_U_REST ? ${P}_U_REST : (pick < ustar ? ustar : pick);
        }
        m = ${P}_BIG;
        for (j = 0; j < n; ++j) {
            ${p}_real v = c[j] - g[j] * pick;
            m = v < m ? v : m;
        }
        *u_out = m >= (${p}_real)0 ? pick : ustar;  /* u* passed: its margin is best >= 0 */
        return 1;
    }
    /* No evaluated control passes: the relation's own ends, moved inward past rounding
     * (then every row holds exactly), and of that interval the point nearest u*. */
    lo = ${P}_U_MIN;
    hi = ${P}_U_MAX;
    for (j = 0; j < n; ++j) {
        ${p}_real b;
        if (g[j] < (${p}_real)0) {
            b = c[j] / g[j];
            b += ${P}_INWARD(b);
            lo = b > lo ? b : lo;
        } else if (g[j] > (${p}_real)0) {
            b = c[j] / g[j];
            b -= ${P}_INWARD(b);
            hi = b < hi ? b : hi;
        } else if (c[j] < (${p}_real)0) {
            return 0;
        }
    }
    if (!(lo <= hi)) {
        return 0;
    }
    *u_out = ustar < lo ? lo : (ustar > hi ? hi : ustar);
    return 1;
}

''')

UNION_SOURCE = Template('''\
/* The union search, for a target of several pieces. */
#define ${P}_NSEG ${nseg}u
#define ${P}_MAX_TERMS ${maxterms}
#define ${P}_MAX_CAND ${maxcand}
#define ${P}_SQRT_ITER ${sqrt_iter}
#define ${P}_MAX_PIECES ${maxpieces}
/* An interval end this close (in u) to another piece's interval is a junction. */
#define ${P}_JUNCTION (${junction})
/* z = q / metric of the next state: z = AZ q + CZ + WZ u; WW = |WZ|^2. */
#define ${P}_AZ00 (${az00})
#define ${P}_AZ01 (${az01})
#define ${P}_AZ10 (${az10})
#define ${P}_AZ11 (${az11})
#define ${P}_CZ0 (${cz0})
#define ${P}_CZ1 (${cz1})
#define ${P}_WZ0 (${wz0})
#define ${P}_WZ1 (${wz1})
#define ${P}_WW (${ww})
/* A quadratic whose leading coefficient is below QUAD WW is solved as a linear one. */
#define ${P}_QUAD (${quad})

/* One boundary term along z(u): a segment (line = 1) with signed distance s + k u and
 * foot a + p u, counted where t0 <= foot <= t1; or a vertex (line = 0) at z(u) - (s, k)
 * = (s + WZ0 u, k + WZ1 u). */
typedef struct {
    ${p}_real s, k, a, p, t0, t1;
    int line;
} ${p}_term;

/* The square root of x >= 0 without libm: a bit-level first guess (relative error below
 * 4.5 %) and SQRT_ITER Newton steps, each squaring the relative error. */
static ${p}_real ${p}_sqrt(${p}_real x)
{
    union {
        ${p}_real f;
        ${uint} i;
    } v;
    ${p}_real y;
    unsigned it;
    if (!(x > (${p}_real)0)) {
        return (${p}_real)0;
    }
    v.f = x;
    v.i = (v.i >> 1) + ${magic};
    y = v.f;
    for (it = 0; it < ${P}_SQRT_ITER; ++it) {
        y = (y + x / y) * (${p}_real)0.5;
    }
    return y;
}

/* The distance of z(u) to one term (BIG where a segment's foot is off it). */
static ${p}_real ${p}_value(const ${p}_term *t, ${p}_real u)
{
    if (t->line) {
        ${p}_real foot = t->a + t->p * u, s = t->s + t->k * u;
        if (foot < t->t0 || foot > t->t1) {
            return ${P}_BIG;
        }
        return ${p}_abs(s);
    } else {
        ${p}_real d0 = t->s + ${P}_WZ0 * u, d1 = t->k + ${P}_WZ1 * u;
        return ${p}_sqrt(d0 * d0 + d1 * d1);
    }
}

/* The margin of u: the distance of z(u) to the nearest of the piece's terms (0 if none
 * counts, which the emitter's pruning rules out). */
static ${p}_real ${p}_margin(const ${p}_term *t, unsigned nt, ${p}_real u)
{
    ${p}_real best = ${P}_BIG;
    unsigned j;
    for (j = 0; j < nt; ++j) {
        ${p}_real v;
        if (t[j].line) {
            ${p}_real foot = t[j].a + t[j].p * u;
            if (foot < t[j].t0 || foot > t[j].t1) {
                continue;
            }
            v = t[j].s + t[j].k * u;
            v = v * v;
        } else {
            ${p}_real d0 = t[j].s + ${P}_WZ0 * u, d1 = t[j].k + ${P}_WZ1 * u;
            v = d0 * d0 + d1 * d1;
        }
        best = v < best ? v : best;
    }
    return best < ${P}_BIG ? ${p}_sqrt(best) : (${p}_real)0;
}

/* The crossings u of terms a and b where one rises and the other falls (a local maximum
 * of the smaller of the two); at most 2, written to r. */
static unsigned ${p}_crossings(const ${p}_term *a, const ${p}_term *b, ${p}_real r[2])
{
    unsigned n = 0, i, found;
    ${p}_real x[2];
    if (!a->line && b->line) {
        const ${p}_term *t = a;
        a = b;
        b = t;
    }
    if (a->line && b->line) {
        /* s_a = s_b, both positive, with slopes k_a and k_b of opposite signs. */
        if (a->k * b->k > (${p}_real)0 || a->k == b->k) {
            return 0;
        }
        r[0] = (b->s - a->s) / (a->k - b->k);
        return a->s + a->k * r[0] > (${p}_real)0 ? 1u : 0u;
    }
    if (a->line) {
        /* (s + k u)^2 = |d + WZ u|^2 with s + k u > 0:
         * (WW - k^2) u^2 + 2 (d . WZ - s k) u + |d|^2 - s^2 = 0. */
        ${p}_real dw = b->s * ${P}_WZ0 + b->k * ${P}_WZ1;
        ${p}_real qa = ${P}_WW - a->k * a->k, qb = dw - a->s * a->k;
        ${p}_real qc = (b->s * b->s + b->k * b->k) - a->s * a->s;
        if (qa > ${P}_QUAD * ${P}_WW) {
            ${p}_real disc = qb * qb - qa * qc, sq, h;
            if (disc < (${p}_real)0) {
                return 0;
            }
            sq = ${p}_sqrt(disc);
            h = -(qb + (qb >= (${p}_real)0 ? sq : -sq));
            x[0] = h / qa;
            found = 1;
            if (h != (${p}_real)0) {
                x[1] = qc / h;
                found = 2;
            }
        } else if (qb != (${p}_real)0) {
            x[0] = -qc / ((${p}_real)2 * qb);
            found = 1;
        } else {
            return 0;
        }
        for (i = 0; i < found; ++i) {
            ${p}_real s = a->s + a->k * x[i], slope = dw + ${P}_WW * x[i];
            if (s > (${p}_real)0 && a->k * slope <= (${p}_real)0) {
                r[n++] = x[i];
            }
        }
        return n;
    }
    {
        /* |d_a + WZ u|^2 = |d_b + WZ u|^2: 2 (d_a - d_b) . WZ u = (d_b - d_a) . (d_b + d_a). */
        ${p}_real e0 = a->s - b->s, e1 = a->k - b->k;
        ${p}_real den = (${p}_real)2 * (e0 * ${P}_WZ0 + e1 * ${P}_WZ1), sa, sb;
        if (den == (${p}_real)0) {
            return 0;
        }
        r[0] = -(e0 * (a->s + b->s) + e1 * (a->k + b->k)) / den;
        sa = a->s * ${P}_WZ0 + a->k * ${P}_WZ1 + ${P}_WW * r[0];
        sb = b->s * ${P}_WZ0 + b->k * ${P}_WZ1 + ${P}_WW * r[0];
        return sa * sb <= (${p}_real)0 ? 1u : 0u;
    }
}

/* Keep candidate u with margin m unless it is below the running best by more than the
 * tie tolerance (then it cannot be chosen). */
static void ${p}_keep(${p}_real u, ${p}_real m, int junction, ${p}_real *cu, ${p}_real *cm, unsigned char *cj, unsigned *nc, ${p}_real *run)
{
    if (m < *run - ${P}_TIE_TOL || *nc >= (unsigned)${P}_MAX_CAND) {
        return;
    }
    *run = m > *run ? m : *run;
    cu[*nc] = u;
    cm[*nc] = m;
    cj[*nc] = (unsigned char)junction;
    *nc += 1u;
}

/* Whether u lies in one of the np sound intervals [lo_i, hi_i] widened by w, other than
 * interval `skip` (w = 0, skip = np: whether u is sound). */
static int ${p}_related(const ${p}_real *lo, const ${p}_real *hi, unsigned np, ${p}_real u, ${p}_real w, unsigned skip)
{
    unsigned i;
    for (i = 0; i < np; ++i) {
        if (i != skip && u >= lo[i] - w && u <= hi[i] + w) {
            return 1;
        }
    }
    return 0;
}

/* The union search.  Per piece of the target that f(cell, U) meets, its relation interval
 * [lo, hi] from its rows, the ends moved inward past rounding: every control in it
 * satisfies every lowered row exactly (sound).  Then the path z(u) from the smallest lo
 * to the largest hi is walked through the target's grid of cells (zgrid); in each cell
 * its boundary terms are set up and the candidates there kept: the interval ends and
 * rest, and the crossings of two of its terms that lie in an interval and are lowest
 * there.  Then the choice among all candidates.  Returns 0 when no piece has a sound
 * control. */
static int ${p}_union(unsigned s, const ${p}_real q[${P}_NX], ${p}_real *u_out)
{
    ${p}_term t[${P}_MAX_TERMS];
    ${p}_real cu[${P}_MAX_CAND], cm[${P}_MAX_CAND], plo[${P}_MAX_PIECES], phi[${P}_MAX_PIECES];
    unsigned char cj[${P}_MAX_CAND];
    ${p}_real z0, z1, ua = ${P}_BIG, ub = -${P}_BIG, u, tx, ty, run = -${P}_BIG, pick = ${P}_U_REST;
    const ${p}_real *zg;
    const unsigned short *zd;
    unsigned np = 0, nc = 0, i, j, a, b, cx, cy;
    int found = 0;
    for (; !(${p}_csub[s][0] & ${terms}); ++s) {
        const unsigned short *pr = ${p}_csub[s];
        ${p}_real lo = ${P}_U_MIN, hi = ${P}_U_MAX;
        int empty = 0;
        for (j = 0; j < pr[2]; ++j) {
            const ${p}_real *r = ${p}_crows[${p}_crowidx[pr[1] + j]];
            ${p}_real cj = r[3] - r[0] * q[0] - r[1] * q[1], bj;
            if (r[2] < (${p}_real)0) {
                bj = cj / r[2];
                bj += ${P}_INWARD(bj);
                lo = bj > lo ? bj : lo;
            } else if (r[2] > (${p}_real)0) {
                bj = cj / r[2];
                bj -= ${P}_INWARD(bj);
                hi = bj < hi ? bj : hi;
            } else if (cj < (${p}_real)0) {
                empty = 1;
            }
        }
        if (!empty && lo <= hi) {
            plo[np] = lo;
            phi[np] = hi;
            ++np;
            ua = lo < ua ? lo : ua;
            ub = hi > ub ? hi : ub;
        }
    }
    if (np == 0u) {
        return 0;
    }
    z0 = ${P}_AZ00 * q[0] + ${P}_AZ01 * q[1] + ${P}_CZ0;
    z1 = ${P}_AZ10 * q[0] + ${P}_AZ11 * q[1] + ${P}_CZ1;
    /* zgrid: origin, inverse cell sizes, cell sizes; zdim: cells per axis, first cell. */
    zg = ${p}_zgrid[${p}_csub[s][1]];
    zd = ${p}_zdim[${p}_csub[s][1]];
    tx = (z0 + ${P}_WZ0 * ua - zg[0]) * zg[2];
    ty = (z1 + ${P}_WZ1 * ua - zg[1]) * zg[3];
    tx = tx > (${p}_real)0 ? (tx < (${p}_real)(zd[0] - 1u) ? tx : (${p}_real)(zd[0] - 1u)) : (${p}_real)0;
    ty = ty > (${p}_real)0 ? (ty < (${p}_real)(zd[1] - 1u) ? ty : (${p}_real)(zd[1] - 1u)) : (${p}_real)0;
    cx = (unsigned)tx;
    cy = (unsigned)ty;
    u = ua;
    for (;;) {
        /* This cell holds z(u) for u in [u, un] (up to rounding, inside its widening). */
        ${p}_real ux = ${P}_BIG, uy = ${P}_BIG, un, end;
        const unsigned short *cell = ${p}_zcells[zd[2] + cy * zd[0] + cx];
        const unsigned short *ids = &${p}_termidx[cell[0]], *pairs = ids + cell[1];
        unsigned nt = cell[1];
        int last;
        if (${P}_WZ0 > (${p}_real)0) {
            ux = (zg[0] + (${p}_real)(cx + 1u) * zg[4] - z0) / ${P}_WZ0;
        } else if (${P}_WZ0 < (${p}_real)0) {
            ux = (zg[0] + (${p}_real)cx * zg[4] - z0) / ${P}_WZ0;
        }
        if (${P}_WZ1 > (${p}_real)0) {
            uy = (zg[1] + (${p}_real)(cy + 1u) * zg[5] - z1) / ${P}_WZ1;
        } else if (${P}_WZ1 < (${p}_real)0) {
            uy = (zg[1] + (${p}_real)cy * zg[5] - z1) / ${P}_WZ1;
        }
        un = ux < uy ? ux : uy;
        last = !(un < ub);
        end = last ? ub : un;
        for (j = 0; j < nt; ++j) {
            unsigned id = ids[j];
            if (id < ${P}_NSEG) {
                const ${p}_real *sg = ${p}_segs[id];
                t[j].s = sg[0] * z0 + sg[1] * z1 - sg[2];
                t[j].k = sg[0] * ${P}_WZ0 + sg[1] * ${P}_WZ1;
                t[j].a = sg[1] * z0 - sg[0] * z1;
                t[j].p = sg[1] * ${P}_WZ0 - sg[0] * ${P}_WZ1;
                t[j].t0 = sg[3];
                t[j].t1 = sg[4];
                t[j].line = 1;
            } else {
                const ${p}_real *v = ${p}_verts[id - ${P}_NSEG];
                t[j].s = z0 - v[0];
                t[j].k = z1 - v[1];
                t[j].a = t[j].p = t[j].t0 = t[j].t1 = (${p}_real)0;
                t[j].line = 0;
            }
        }
        /* The interval ends and rest in [u, end) (the last cell: [u, end]).  An end next to
         * another piece's interval is a junction (a shared edge, the rounding gap between
         * the two): a candidate only when no other is within the tie tolerance. */
        for (i = 0; i <= 2u * np; ++i) {
            ${p}_real x = i == 2u * np ? ${P}_U_REST : (i % 2u ? phi[i / 2u] : plo[i / 2u]);
            if (x >= u && (x < end || (last && x <= end)) && (i < 2u * np || ${p}_related(plo, phi, np, x, (${p}_real)0, np))) {
                int junction = i < 2u * np && ${p}_related(plo, phi, np, x, ${P}_JUNCTION, i / 2u);
                ${p}_keep(x, ${p}_margin(t, nt, x), junction, cu, cm, cj, &nc, &run);
            }
        }
        /* The pairs of the cell's terms that can be nearest together (a << 8 | b). */
        for (j = 0; j < cell[2]; ++j) {
            ${p}_real r[2];
            unsigned nr;
            a = (unsigned)pairs[j] >> 8;
            b = (unsigned)pairs[j] & 0xFFu;
            nr = ${p}_crossings(&t[a], &t[b], r);
            for (i = 0; i < nr; ++i) {
                ${p}_real va, vb, top, m, x = r[i];
                if (!(x >= u && (x < end || (last && x <= end)) && ${p}_related(plo, phi, np, x, (${p}_real)0, np))) {
                    continue;
                }
                va = ${p}_value(&t[a], x);
                vb = ${p}_value(&t[b], x);
                top = va < vb ? va : vb;
                if (top == ${P}_BIG || top < run - ${P}_TIE_TOL) {
                    continue;  /* a foot off its segment, or no better than kept */
                }
                m = ${p}_margin(t, nt, x);
                if (m >= top - ${P}_MARGIN_ERR) {  /* the two are lowest there */
                    ${p}_keep(x, m, 0, cu, cm, cj, &nc, &run);
                }
            }
        }
        if (last) {
            break;
        }
        /* The next cell: across the grid line the path meets first (both at a corner). */
        if (!(ux > uy)) {
            if (${P}_WZ0 > (${p}_real)0 ? cx + 1u >= zd[0] : cx == 0u) {
                break;  /* the path leaves the grid, and the target with it */
            }
            cx = ${P}_WZ0 > (${p}_real)0 ? cx + 1u : cx - 1u;
        }
        if (!(uy > ux)) {
            if (${P}_WZ1 > (${p}_real)0 ? cy + 1u >= zd[1] : cy == 0u) {
                break;
            }
            cy = ${P}_WZ1 > (${p}_real)0 ? cy + 1u : cy - 1u;
        }
        u = un;
    }
    /* Of the candidates within the tie tolerance of the best, the closest to 0, then the
     * smaller; junction ends only when there is no other. */
    for (a = 0; a < 2u && !found; ++a) {
        for (i = 0; i < nc; ++i) {
            if (cm[i] >= run - ${P}_TIE_TOL && cj[i] == (unsigned char)a) {
                ${p}_real au = ${p}_abs(cu[i]), ap = ${p}_abs(pick);
                if (!found || au < ap || (au == ap && cu[i] < pick)) {
                    pick = cu[i];
                    found = 1;
                }
            }
        }
    }
    if (!found) {
        return 0;
    }
    *u_out = pick;
    return 1;
}

''')

SOURCE = Template('''\
/* ${p}.c: tables and controller for scenario ${scenario}, exported by navreach ${version}.
 * See ${p}.h.  C99, no dynamic memory, no libm, no mutable global state. */
#include <float.h>
#include <stddef.h>
#include <stdint.h>
#include "${p}.h"

#define ${P}_GRID ${grid}
#define ${P}_MAX_ITER ${maxit}
#define ${P}_MAX_ROWS ${maxrows}
#define ${P}_BIG ((${p}_real)${real_max})
/* The control of U closest to 0. */
#define ${P}_U_REST (${P}_U_MIN > (${p}_real)0 ? ${P}_U_MIN : (${P}_U_MAX < (${p}_real)0 ? ${P}_U_MAX : (${p}_real)0))
/* How far a relation end computed by a division is moved inward (past its rounding). */
#define ${P}_SHRINK (${shrink})
#define ${P}_INWARD(x) (${p}_abs(x) * ${P}_SHRINK + (${p}_real)${real_min})

/* rows: a1, a2, b' (q in the piece when a . q <= b'; b' raised for D and O, lowered for
 * G and R_k, by the margin).  crows: eta1, eta2, g, rho' of the target pieces: the slack
 * rho' - eta . q - g u of f(q, u), a distance in z = q / metric lowered by Delta.
 * nodes: the cells, GRID x GRID row-major (x fastest) then the children of split cells:
 * first entry and count, or first child (4, row-major) and 0xFFFF.  entries: set (0 = D,
 * 1 = G, 2 = O, 2 + k = R_k) << 8 | number of rows, first row in rowidx (the rows to test
 * there; none: the cell lies in the piece), first row in csub (${none}: none).  csub:
 * flags | target piece, first and count in crowidx (the piece's rows that can bind from
 * this cell); flag ${terms}: instead first and count in termidx (the boundary terms of
 * the piece row before it); flag ${last}: the entry's last row.  segs: n1, n2, beta, t0,
 * t1 of a boundary segment in z (distance n . z - beta, foot (n2, -n1) . z in [t0, t1]);
 * verts: a vertex in z; termidx: a segment, or NSEG + a vertex. */
${tables}
static int ${p}_rows_hold(unsigned first, unsigned count, const ${p}_real q[${P}_NX])
{
    unsigned j;
    for (j = first; j < first + count; ++j) {
        const ${p}_real *a = ${p}_rows[${p}_rowidx[j]];
        if (a[2] - a[0] * q[0] - a[1] * q[1] < (${p}_real)0) {
            return 0;
        }
    }
    return 1;
}

static ${p}_real ${p}_abs(${p}_real x)
{
    return x < (${p}_real)0 ? -x : x;
}

${concave}${union}${p}_status ${p}_control(const ${p}_real q[${P}_NX], ${p}_real *u, int *steps)
{
    unsigned node, e, ix, iy;
    ${p}_real t0, t1;
    if (u != NULL) {
        *u = ${P}_U_REST;
    }
    if (steps != NULL) {
        *steps = -1;
    }
    if (q == NULL || u == NULL || steps == NULL) {
        return ${P}_BAD_INPUT;
    }
    /* NaN fails every comparison; infinities exceed the largest finite value. */
    if (!(q[0] >= -${P}_BIG && q[0] <= ${P}_BIG && q[1] >= -${P}_BIG && q[1] <= ${P}_BIG)) {
        return ${P}_BAD_INPUT;
    }
    /* Outside the domain's box, hence outside D; inside it the rounding bounds hold. */
    if (q[0] < ${P}_LO_0 || q[0] > ${P}_HI_0 || q[1] < ${P}_LO_1 || q[1] > ${P}_HI_1) {
        return ${P}_OUTSIDE;
    }
    t0 = (q[0] - ${P}_LO_0) * ${P}_INV_0;
    t1 = (q[1] - ${P}_LO_1) * ${P}_INV_1;
    ix = (unsigned)t0;
    iy = (unsigned)t1;
    ix = ix < ${P}_GRID ? ix : ${P}_GRID - 1u;
    iy = iy < ${P}_GRID ? iy : ${P}_GRID - 1u;
    node = iy * ${P}_GRID + ix;
    while (${p}_nodes[node][1] == 0xFFFFu) {
        /* Exact: t - ix lies in [0, 2) and doubling is exact. */
        t0 = (t0 - (${p}_real)ix) * (${p}_real)2;
        t1 = (t1 - (${p}_real)iy) * (${p}_real)2;
        ix = (unsigned)t0;
        iy = (unsigned)t1;
        ix = ix < 1u ? ix : 1u;
        iy = iy < 1u ? iy : 1u;
        node = ${p}_nodes[node][0] + iy * 2u + ix;
    }
    for (e = ${p}_nodes[node][0]; e < (unsigned)${p}_nodes[node][0] + ${p}_nodes[node][1]; ++e) {
        const unsigned short *t = ${p}_entries[e];
        unsigned set = (unsigned)t[0] >> 8;
        int hit = ${p}_rows_hold(t[1], t[0] & 0xFFu, q);
        if (set == 0u) {
            if (!hit) {
                return ${P}_OUTSIDE;
            }
        } else if (hit) {
            unsigned s = t[2];
            int ok = 0;
            if (set == 1u) {
                *steps = 0;
                return ${P}_GOAL;
            }
            if (set == 2u) {
                return ${P}_OBSTACLE;
            }
            if (s != ${none}) {
                ${dispatch}
            }
            if (!ok) {
                return ${P}_LOST;
            }
            *steps = (int)set - 2;
            return ${P}_REACHABLE;
        }
    }
    return ${P}_LOST;
}
''')

# ----------------------------------------------------------------------------------------
# The emulation harness (tests and `make firmware-emulate`): a bare-metal program for the
# Cortex-M4 of QEMU's mps2-an386 board that calls the controller on a fixed list of states
# and prints each answer over semihosting.  Not part of the export.

EMU_STARTUP = Template('''\
/* startup.c: vector table and reset handler for QEMU's mps2-an386 (Cortex-M4F), with
 * semihosting through bkpt 0xAB.  No C library. */
extern int main(void);
extern unsigned long _estack, _sidata, _sdata, _edata, _sbss, _ebss;
void ${p}_emu_reset(void);
int ${p}_emu_semihost(int op, const void *arg);

static void ${p}_emu_halt(void)
{
    for (;;) {
    }
}

/* Initial stack pointer, reset, NMI, hard fault and the other exceptions: halt. */
__attribute__((section(".isr_vector"), used)) const unsigned long ${p}_emu_vectors[16] = {
    (unsigned long)&_estack, (unsigned long)${p}_emu_reset, (unsigned long)${p}_emu_halt,
    (unsigned long)${p}_emu_halt, (unsigned long)${p}_emu_halt, (unsigned long)${p}_emu_halt,
    (unsigned long)${p}_emu_halt, 0, 0, 0, 0, (unsigned long)${p}_emu_halt,
    (unsigned long)${p}_emu_halt, 0, (unsigned long)${p}_emu_halt, (unsigned long)${p}_emu_halt,
};

int ${p}_emu_semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void ${p}_emu_reset(void)
{
    unsigned long *src = &_sidata, *dst = &_sdata;
    *(volatile unsigned long *)0xE000ED88UL |= 0xFUL << 20;  /* CPACR: CP10, CP11 full access */
    __asm__ volatile("dsb\\n\\tisb");
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; ++dst) {
        *dst = 0;
    }
    main();
    ${p}_emu_semihost(0x18, (const void *)0x20026UL);  /* SYS_EXIT, ADP_Stopped_ApplicationExit */
    ${p}_emu_halt();
}
''')

EMU_LINKER = Template('''\
/* link.ld: mps2-an386 memory map (code in SSRAM1 at 0, data in SSRAM2/3 at 0x20000000). */
MEMORY
{
  FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(${p}_emu_reset)
SECTIONS
{
  .text : { KEEP(*(.isr_vector)) *(.text*) *(.rodata*) } > FLASH
  _sidata = LOADADDR(.data);
  .data : { _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  .bss : { _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > RAM
  _estack = ORIGIN(RAM) + LENGTH(RAM);
}
''')

EMU_MAIN = Template('''\
/* main.c: ${p}_control on ${count} fixed states (float bit patterns); one line per state,
 * "status steps u" in hexadecimal (u as its bit pattern), then "end". */
#include "${p}.h"

int ${p}_emu_semihost(int op, const void *arg);

static const unsigned long ${p}_emu_states[${count}][2] = {
${states}
};

static char *${p}_emu_hex(char *p, unsigned long v)
{
    int i;
    for (i = 7; i >= 0; --i) {
        *p++ = "0123456789abcdef"[(v >> (4 * i)) & 0xFu];
    }
    return p;
}

int main(void)
{
    unsigned i;
    char line[32];
    for (i = 0; i < ${count}u; ++i) {
        union {
            unsigned long i;
            ${p}_real f;
        } x, y, u;
        ${p}_real q[2];
        int steps;
        unsigned long status;
        char *p = line;
        x.i = ${p}_emu_states[i][0];
        y.i = ${p}_emu_states[i][1];
        q[0] = x.f;
        q[1] = y.f;
        status = (unsigned long)${p}_control(q, &u.f, &steps);
        p = ${p}_emu_hex(p, status);
        *p++ = ' ';
        p = ${p}_emu_hex(p, (unsigned long)steps);
        *p++ = ' ';
        p = ${p}_emu_hex(p, u.i);
        *p++ = '\\n';
        *p = 0;
        ${p}_emu_semihost(0x04, line);  /* SYS_WRITE0 */
    }
    ${p}_emu_semihost(0x04, "end\\n");
    return 0;
}
''')
