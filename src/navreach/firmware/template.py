"""The C templates of the export (``string.Template``: ``${P}`` is the upper-case prefix)."""

from string import Template

HEADER = Template('''\
/* ${p}.h: reachable-set controller exported by navreach ${version}.
 *
 * Scenario: ${scenario} (SHA-256 ${sha}); K = ${K}; arithmetic: ${precision}.
 * State: ${units}.  Domain box: ${dom}.
 *
 * ${p}_control(q, u, steps) classifies the apex state q (outside D, in G, in O, in some
 * R_k with k >= 1, or lost) and picks u.  What *u and *steps hold:
 *   ${P}_REACHABLE   *steps = k = min J_q (1..K); *u maps q into R_{k-1} (sound, below).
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
 * Choice of u: the control of U maximizing the distance (scaled by the scenario metric)
 * of f(q, u) to the boundary of a piece of R_{k-1}.  That distance is a concave,
 * piecewise-linear function of u; a bracketed Newton search (at most ${P}_MAX_ITER
 * passes, starting at the control closest to 0) finds its maximum, and of the points
 * evaluated within ${P}_TIE_TOL of the best, the one closest to 0 is returned.  When
 * R_{k-1} is one convex piece (every bundled hopper scenario) this is navreach query's
 * rule up to the tolerance and the tie rule (query returns the maximizer closest to 0,
 * this returns the closest one it evaluated); with several pieces it maximizes the
 * distance to the boundary of the best piece, a lower bound on the distance to the
 * boundary of the union that navreach query maximizes.
 *
 * Soundness: every row is evaluated only for q in D's box, so that its float rounding
 * error is below 4.01 u_r (|a1| Q1 + |a2| Q2 + |b|) (u_r the unit roundoff, Q the box
 * bounds); the stored right-hand sides are moved by twice that (8 u_r (...), lowered for
 * G, R_k and the control rows, raised for D and O).  A returned REACHABLE u, applied to
 * the exact map, lands in R_{k-1}: the rows of its piece that can bind from the cell were
 * checked with the lowered right-hand side, and the others are provably slacker.
 * A state within ${P}_CLASS_MARGIN (state units) of the boundary of a piece of D, G, O or
 * some R_k, or a reachable one whose best next state lies within ${P}_CONTROL_MARGIN of
 * the boundary of R_{k-1}, can get another status or steps than navreach query (outside
 * or obstacle for a state just inside D or just outside O, not goal or not reachable for
 * a state just inside G or R_k, LOST when no control passes the check); no other state
 * can, except that a search ending after ${P}_MAX_ITER passes before it reaches a point
 * that passes the check also returns LOST (not seen on the test states).
 * Stack use: 3 x ${P}_MAX_ROWS reals in the search.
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
#define ${P}_TIE_TOL (${tie})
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

SOURCE = Template('''\
/* ${p}.c: tables and controller for scenario ${scenario}, exported by navreach ${version}.
 * See ${p}.h.  C99, no dynamic memory, no libm, no mutable global state. */
#include <float.h>
#include <stddef.h>
#include "${p}.h"

#define ${P}_GRID ${grid}
#define ${P}_MAX_ITER ${maxit}
#define ${P}_MAX_ROWS ${maxrows}
#define ${P}_BIG ((${p}_real)${real_max})
/* The control of U closest to 0. */
#define ${P}_U_REST (${P}_U_MIN > (${p}_real)0 ? ${P}_U_MIN : (${P}_U_MAX < (${p}_real)0 ? ${P}_U_MAX : (${p}_real)0))

/* rows: a1, a2, b' (q in the piece when a . q <= b'; b' raised for D and O, lowered for
 * G and R_k, by the margin).  crows: h1, h2, g, r', w: f(q, u) is in a piece of R_{k-1}
 * when h . q + g u <= r' (r' lowered by the margin); w scales a slack to a distance.
 * nodes: the cells, GRID x GRID row-major (x fastest) then the children of split cells:
 * first entry and count, or first child (4, row-major) and 0xFFFF.  entries: set (0 = D,
 * 1 = G, 2 = O, 2 + k = R_k), first and count in rowidx (the rows to test there; none: the
 * cell lies in the piece), first and count in csub.  csub: crows piece, first and count
 * in crowidx (the rows of the piece of R_{k-1} that can bind from this cell). */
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

/* The search over one piece of R_{k-1}: the lower envelope m(u) = min_j w_j (alpha_j - g_j u)
 * is concave; each pass evaluates it, moves the bracket [lo, hi] around its maximum and
 * jumps to the crossing of the lowest increasing and the lowest decreasing row (Newton's
 * step on a piecewise-linear function), or halves the bracket when that jump leaves it.
 * Returns 1 with *u_out, *m_out when the best point passes every row (the soundness check). */
static int ${p}_search(unsigned first, unsigned n, const ${p}_real q[${P}_NX], ${p}_real *u_out, ${p}_real *m_out)
{
    ${p}_real alpha[${P}_MAX_ROWS], g[${P}_MAX_ROWS], w[${P}_MAX_ROWS];
    ${p}_real lo = ${P}_U_MIN, hi = ${P}_U_MAX, u = ${P}_U_REST;
    ${p}_real best = -${P}_BIG, pick = ${P}_U_REST;
    unsigned j, it;
    int lo_seen = 0, hi_seen = 0;
    for (j = 0; j < n; ++j) {
        const ${p}_real *r = ${p}_crows[${p}_crowidx[first + j]];
        alpha[j] = r[3] - r[0] * q[0] - r[1] * q[1];
        g[j] = r[2];
        w[j] = r[4];
    }
    for (it = 0; it < ${P}_MAX_ITER; ++it) {
        ${p}_real mi = ${P}_BIG, md = ${P}_BIG, mf = ${P}_BIG, m, next;
        unsigned ii = 0, id = 0;
        for (j = 0; j < n; ++j) {
            ${p}_real v = w[j] * (alpha[j] - g[j] * u);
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
        if (m > best + ${P}_TIE_TOL) {
            best = m;
            pick = u;
        } else if (m >= best - ${P}_TIE_TOL) {
            if (${p}_abs(u) < ${p}_abs(pick) || (${p}_abs(u) == ${p}_abs(pick) && u < pick)) {
                pick = u;
            }
            if (m > best) {
                best = m;
            }
        }
        if (mi < md) {
            lo = u;  /* an increasing row binds: the maximum lies to the right */
            lo_seen = 1;
        } else if (md < mi) {
            hi = u;
            hi_seen = 1;
        } else {
            break;   /* the crossing itself (or no row depends on u) */
        }
        if (md == ${P}_BIG || mi == ${P}_BIG) {
            next = md == ${P}_BIG ? hi : lo;
        } else {
            next = (w[ii] * alpha[ii] - w[id] * alpha[id]) / (w[ii] * g[ii] - w[id] * g[id]);
        }
        /* Beyond the bracket: try its end if that is a bound of U not yet evaluated,
         * else halve the bracket. */
        if (!(next < hi)) {
            next = hi_seen ? lo + (hi - lo) / (${p}_real)2 : hi;
        } else if (!(next > lo)) {
            next = lo_seen ? lo + (hi - lo) / (${p}_real)2 : lo;
        }
        if (next == u) {
            break;
        }
        u = next;
    }
    for (j = 0; j < n; ++j) {
        if (alpha[j] - g[j] * pick < (${p}_real)0) {
            return 0;
        }
    }
    *u_out = pick;
    *m_out = best;
    return 1;
}

${p}_status ${p}_control(const ${p}_real q[${P}_NX], ${p}_real *u, int *steps)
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
        int hit = ${p}_rows_hold(t[1], t[2], q);
        if (t[0] == 0u) {
            if (!hit) {
                return ${P}_OUTSIDE;
            }
        } else if (hit) {
            if (t[0] == 1u) {
                *steps = 0;
                return ${P}_GOAL;
            }
            if (t[0] == 2u) {
                return ${P}_OBSTACLE;
            } else {
                unsigned s;
                int found = 0;
                ${p}_real best = -${P}_BIG, uc, mc;
                for (s = t[3]; s < (unsigned)t[3] + t[4]; ++s) {
                    const unsigned short *c = ${p}_csub[s];
                    if (${p}_search(c[1], c[2], q, &uc, &mc) && (!found || mc > best)) {
                        found = 1;
                        best = mc;
                        *u = uc;
                    }
                }
                if (!found) {
                    return ${P}_LOST;
                }
                *steps = (int)t[0] - 2;
                return ${P}_REACHABLE;
            }
        }
    }
    return ${P}_LOST;
}
''')
