/* joint_traj.c — the wheel-centre trajectory x_o(z) over a joint (section 2, eqs 1-4).
 *
 * x_o(z) = min over supported s of g(z, s) = y(s) + k(s - z), k(u) = r - sqrt(r^2 - u^2):
 * the lower envelope of the rolling circle. Tangential contact (eq. 1), pivoting about a
 * corner (eqs 2, 4) and the wide gap (eq. 3) are all local minima of g in s; the global
 * minimum switches between them at kinks.
 *
 * Design. k is convex, so g is a Monge array and the contact s*(z) is non-decreasing.
 *  1. The surface (both sides, corners s = +-w/2 exactly, profile knots, dip ends) is
 *     sampled every RI_DS (profile knot intervals at least RI_SUB times); only
 *     |s - z| <= U = sqrt(2 r (y_max - y_min + k(w/2))) matters. Per sample interval,
 *     cb bounds how far g can dip below its end values (from max g'').
 *  2. A base grid of z nodes (fine near the gap, coarse far away, plus the images z =
 *     s + r sin(atan y'(s)) of the surface's curvature breaks and of the corners) gets its
 *     discrete row minima by monotone divide and conquer, O((N + M) log N).
 *  3. A sweep follows the current contact branch (downhill walk on the samples + safeguarded
 *     Newton on dg/ds = 0, clamped to the side, so corners are exact). When the global
 *     minimum sits in another basin, the kink is located by Illinois regula falsi on the
 *     difference of the two branches (backtracking over nodes the discrete search
 *     misjudged, recursing if a third branch undercuts at the kink), and stored as two
 *     nodes at the same z (left and right branch).
 *  4. Every Hermite interval is checked at its midpoint against the exact envelope
 *     (search limited to the contacts of its nodes, by monotonicity; every sample interval
 *     cb allows is minimised) and split until it passes; an interval < RI_KINK_DZ that
 *     still fails holds a kink the sweep missed (a barrier finer than the samples).
 *  5. Node values are exact minima; slopes are exact by the envelope theorem,
 *     dx_o/dz = (z - s*) / sqrt(r^2 - (s* - z)^2). Evaluation is piecewise cubic Hermite.
 * Dipped and flat joints skip the samples (steps 1 and 2's discrete search): each side is
 * C1 and convex there, so g(z, .) has one minimum per side, found by the safeguarded Newton
 * over the whole side; a branch is a side, the global minimum the lower of the two. Steps 3-5
 * are the same, and the node table agrees with the sampled search's to rounding (x_o within
 * 2e-16 m, slopes 5e-14) at a fifth of the cost (the Fig. 7 joint: 1.80 -> 0.25 M instr).
 * The object is immutable after ri_trajectory_new(); evaluation is re-entrant. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "joint_surface.h"
#include "railimpact/joint.h"

#define RI_DS 1.0e-3        /* surface sample spacing, m */
#define RI_H_NEAR 4.0e-3    /* node spacing near the gap, m */
#define RI_H_FAR 25.0e-3    /* node spacing elsewhere, m */
#define RI_TOL_SAME 1e-10   /* two refined contacts closer than this are one branch, m */
#define RI_TOL_F 1e-15      /* value margin for "strictly lower", m */
#define RI_TOL_FAR 1e-12    /* departure from the far field that defines the extent, m */
#define RI_MAX_POP 16       /* backtracking depth over misjudged nodes */
#define RI_TOL_VERIFY 1e-10 /* accepted Hermite error at an interval's midpoint, m */
#define RI_KINK_DZ 1e-6     /* an interval this short that still fails holds a kink, m */
#define RI_LOCAL_DS 1e-4    /* Newton bracket half-width for branch continuation, m */
#define RI_SUB 4            /* minimum samples per profile knot interval */
#define RI_DS_MIN 1e-4      /* ... unless that makes them closer than this, m */
#define RI_IMAGE_DS 1e-3    /* profile knots closer than this get no node of their own, m */

struct ri_trajectory {
    ri_surface S;
    double *pz, *py, *pm; /* owned copies of the profile and its PCHIP slopes */
    double r, U;
    int convex;        /* dipped or flat: g(z, .) is convex on each side (see below) */
    double s_lo, s_hi; /* the surface considered: [s_lo, s_hi] */
    double *cb;        /* per sample interval: how far g can dip below its end values, m */
    size_t ns;         /* surface samples, sorted by s; side of each */
    double *ss, *sy;
    unsigned char *sside;
    size_t nn;                  /* nodes (kinks appear twice) */
    double *nz, *nx, *nd, *ncs; /* z, x_o, dx_o/dz, contact s* */
    size_t nk;
    double *kz;
    double z_begin, z_end, x_end;
};

typedef struct contact {
    double s;     /* contact point on the rail, m */
    double f;     /* x_o at this z on this branch, m */
    double slope; /* dx_o/dz */
    size_t j;     /* nearest sample of the branch's basin (sampled surfaces) */
    int side;     /* the side of the gap s lies on */
} contact;

/* k(u) = r - sqrt(r^2 - u^2) without cancellation */
static double kern(double u, double r)
{
    return u * u / (r + sqrt((r - u) * (r + u)));
}

static double sample_g(const ri_trajectory *T, double z, size_t j)
{
    const double u = T->ss[j] - z;
    return fabs(u) < T->r ? T->sy[j] + kern(u, T->r) : INFINITY;
}

static int same_side(const ri_trajectory *T, size_t j, size_t k)
{
    return T->sside[j] == T->sside[k];
}

/* Downhill walk on the samples of one side from j to a discrete local minimum. */
static size_t walk(const ri_trajectory *T, double z, size_t j)
{
    double g0 = sample_g(T, z, j);
    while (!isfinite(g0)) { /* only when U is close to r: step towards z */
        const size_t k = T->ss[j] < z ? j + 1 : j - 1;
        if (k >= T->ns || !same_side(T, j, k)) {
            return j;
        }
        j = k;
        g0 = sample_g(T, z, j);
    }
    for (;;) {
        if (j + 1 < T->ns && same_side(T, j, j + 1)) {
            const double g1 = sample_g(T, z, j + 1);
            if (g1 < g0) {
                j++;
                g0 = g1;
                continue;
            }
        }
        if (j > 0 && same_side(T, j, j - 1)) {
            const double g1 = sample_g(T, z, j - 1);
            if (g1 < g0) {
                j--;
                g0 = g1;
                continue;
            }
        }
        return j;
    }
}

/* dg/ds and d2g/ds2 at s on one side */
static void dg(const ri_trajectory *T, int side, double z, double s, double *d1, double *d2)
{
    double y, yp, ypp;
    ri_surface_eval(&T->S, side, s, &y, &yp, &ypp);
    const double u = s - z, q = sqrt((T->r - u) * (T->r + u));
    *d1 = yp + u / q;
    *d2 = ypp + T->r * T->r / (q * q * q);
}

/* Minimum of g(z, .) on [a, b] (one side): boundary, or root of dg/ds by safeguarded Newton. */
static double newton_min(const ri_trajectory *T, int side, double z, double a, double b,
                         double s)
{
    double fa, fb, dd;
    dg(T, side, z, a, &fa, &dd);
    if (fa >= 0.0) {
        return a;
    }
    dg(T, side, z, b, &fb, &dd);
    if (fb <= 0.0) {
        return b;
    }
    if (!(s > a && s < b)) {
        s = 0.5 * (a + b);
    }
    for (int it = 0; it < 100; it++) {
        double f, f2;
        dg(T, side, z, s, &f, &f2);
        if (f == 0.0) {
            return s;
        }
        if (f < 0.0) {
            a = s;
        } else {
            b = s;
        }
        double sn = s - f / f2;
        if (f2 > 0.0 && fabs(sn - s) <= 1e-15 * (1.0 + fabs(s))) {
            /* converged (the step may round onto the bracket's end; no bisection then) */
            return fmin(fmax(sn, a), b);
        }
        if (!(f2 > 0.0) || !(sn > a && sn < b)) {
            sn = 0.5 * (a + b);
        }
        if (b - a <= 1e-15 * (1.0 + fabs(s))) {
            return sn;
        }
        s = sn;
    }
    return s;
}

static contact make_contact(const ri_trajectory *T, double z, int side, double s, size_t j)
{
    double y, yp, ypp;
    ri_surface_eval(&T->S, side, s, &y, &yp, &ypp);
    const double u = s - z, q = sqrt((T->r - u) * (T->r + u));
    contact c = {s, y + kern(u, T->r), -u / q, j, side};
    return c;
}

/* The local minimum of the basin around sample j (bracket = neighbouring samples). */
static contact refine(const ri_trajectory *T, double z, size_t j)
{
    const double lim = T->r * (1.0 - 1e-12);
    const int side = T->sside[j];
    contact best = make_contact(T, z, side, T->ss[j], j);
    /* candidates: the sample itself (a corner or a slope break can be the minimum) and an
     * interior minimum of each neighbouring sample interval */
    for (int dir = -1; dir <= 1; dir += 2) {
        const size_t k = dir < 0 ? j - 1 : j + 1;
        if ((dir < 0 && j == 0) || k >= T->ns || !same_side(T, j, k)) {
            continue;
        }
        const double a = fmax(fmin(T->ss[j], T->ss[k]), z - lim);
        const double b = fmin(fmax(T->ss[j], T->ss[k]), z + lim);
        if (!(a < b)) {
            continue;
        }
        const contact c =
            make_contact(T, z, side, newton_min(T, side, z, a, b, 0.5 * (a + b)), j);
        if (c.f < best.f) {
            best = c;
        }
    }
    return best;
}

/* ---- convex sides (dipped and flat joints) ----
 * y is C1 and convex on each side (level, then d (1 - |s|/L)^2 towards the gap) and k is
 * convex, so g(z, .) has a single minimum on each side: a side's branch is that minimum, the
 * global minimum the lower of the two (the side before the gap on a tie, as the samples
 * decide it). Found by the safeguarded Newton over the whole side; no samples needed. */

/* The minimum of g(z, .) on one side within reach of the wheel (f = INFINITY if none),
 * Newton started from guess, a nearby contact. */
static contact side_min(const ri_trajectory *T, double z, int side, double guess)
{
    const double lim = T->r * (1.0 - 1e-12);
    double a = fmax(z - lim, T->s_lo), b = fmin(z + lim, T->s_hi);
    if (side == RI_SIDE_BEFORE) {
        b = fmin(b, -0.5 * T->S.w);
    } else {
        a = fmax(a, 0.5 * T->S.w);
    }
    if (!(a < b)) {
        const contact none = {a, INFINITY, 0.0, 0, side};
        return none;
    }
    return make_contact(T, z, side, newton_min(T, side, z, a, b, guess), 0);
}

/* The global minimum at z of a convex-sided surface; guess: a nearby contact. */
static contact convex_min(const ri_trajectory *T, double z, double guess)
{
    const contact cb = side_min(T, z, RI_SIDE_BEFORE, guess);
    const contact ca = side_min(T, z, RI_SIDE_AFTER, guess);
    return ca.f < cb.f ? ca : cb;
}

/* Branch c continued to z: its side's minimum, or the sample walk's local minimum. */
static contact follow(const ri_trajectory *T, double z, const contact *c)
{
    return T->convex ? side_min(T, z, c->side, c->s) : refine(T, z, walk(T, z, c->j));
}

static int same(const contact *a, const contact *b)
{
    return fabs(a->s - b->s) <= RI_TOL_SAME;
}

/* first sample with s >= x */
static size_t lower_bound(const double *v, size_t n, double x)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if (v[mid] < x) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo;
}

/* first sample with s > x */
static size_t upper_bound(const double *v, size_t n, double x)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if (v[mid] <= x) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo;
}

static size_t argmin_range(const ri_trajectory *T, double z, size_t c0, size_t c1)
{
    size_t lo = lower_bound(T->ss, T->ns, z - T->U);
    size_t hi = lower_bound(T->ss, T->ns, z + T->U);
    lo = lo < c0 ? c0 : lo;
    hi = hi > c1 + 1 ? c1 + 1 : hi;
    if (lo >= hi) {
        return lo > c1 ? c1 : lo;
    }
    size_t best = lo;
    double bv = sample_g(T, z, lo);
    for (size_t c = lo + 1; c < hi; c++) {
        const double v = sample_g(T, z, c);
        if (v < bv) {
            bv = v;
            best = c;
        }
    }
    return best;
}

/* The minimum of g(z, .) on the sample interval [s_k, s_k+1] (one side) if interior. */
static int interval_min(const ri_trajectory *T, double z, size_t k, contact *c)
{
    const double lim = T->r * (1.0 - 1e-12);
    const double a = fmax(T->ss[k], z - lim), b = fmin(T->ss[k + 1], z + lim);
    if (!(a < b)) {
        return 0;
    }
    const int side = T->sside[k];
    *c = make_contact(T, z, side, newton_min(T, side, z, a, b, 0.5 * (a + b)), k);
    return 1;
}

/* Global minimum at z: every sample interval whose end values are within the sampling
 * error (T->emargin) of the best sample is minimised, so near-ties at kinks and narrow
 * basins of bumpy profiles are decided on the continuous surface. */
static contact global_min_in(const ri_trajectory *T, double z, double s_lo, double s_hi)
{
    if (T->convex) { /* s* lies in [s_lo, s_hi]: start from its middle */
        return convex_min(T, z, isfinite(s_lo) && isfinite(s_hi) ? 0.5 * (s_lo + s_hi) : z);
    }
    size_t lo = lower_bound(T->ss, T->ns, fmax(z - T->U, s_lo));
    size_t hi = upper_bound(T->ss, T->ns, fmin(z + T->U, s_hi));
    lo = lo > 0 ? lo - 1 : lo; /* one sample beyond each end */
    hi = hi < T->ns ? hi + 1 : hi;
    if (lo + 1 >= hi) {
        lo = lower_bound(T->ss, T->ns, z - T->U);
        hi = lower_bound(T->ss, T->ns, z + T->U);
    }
    const size_t jb = argmin_range(T, z, lo, hi - 1);
    contact best = refine(T, z, jb);
    double g0 = lo < hi ? sample_g(T, z, lo) : INFINITY;
    for (size_t k = lo; k + 1 < hi; k++) {
        const double g1 = sample_g(T, z, k + 1);
        contact c;
        if (same_side(T, k, k + 1) && fmin(g0, g1) - T->cb[k] <= best.f &&
            interval_min(T, z, k, &c) && c.f < best.f) {
            best = c;
        }
        g0 = g1;
    }
    return best;
}

/* Monge: s*(z) is non-decreasing, so between two nodes it lies between their contacts. */
static contact global_min(const ri_trajectory *T, double z)
{
    return global_min_in(T, z, -INFINITY, INFINITY);
}

/* Row minima of the Monge array g(z_i, s_j) by monotone divide and conquer. */
/* NOLINTNEXTLINE(misc-no-recursion): depth log2(rows); the right half is a loop */
static void dc_argmin(const ri_trajectory *T, const double *z, size_t *arg, size_t r0,
                      size_t r1, size_t c0, size_t c1)
{
    while (r0 < r1) {
        const size_t mid = r0 + (r1 - r0) / 2;
        const size_t best = argmin_range(T, z[mid], c0, c1);
        arg[mid] = best;
        dc_argmin(T, z, arg, r0, mid, c0, best);
        r0 = mid + 1;
        c0 = best;
    }
}

/* ---- growable arrays ---- */

typedef struct bnode {
    double z;
    contact c;
    int kink;
} bnode;

typedef struct builder {
    const ri_trajectory *T;
    bnode *v;
    size_t n, cap;
    int fail;
    size_t budget; /* interval splits the verification may still make */
} builder;

static void push(builder *B, double z, const contact *c, int kink)
{
    if (B->n == B->cap) {
        const size_t cap = B->cap ? 2 * B->cap : 256;
        bnode *v = realloc(B->v, cap * sizeof *v);
        if (!v) {
            B->fail = 1;
            return;
        }
        B->v = v;
        B->cap = cap;
    }
    B->v[B->n].z = z;
    B->v[B->n].c = *c;
    B->v[B->n].kink = kink;
    B->n++;
}

/* A branch continued to z: by the sample walk (large steps) or by Newton near the last
 * contact point (tiny steps, where the walk could slide over a sub-sample barrier). */
typedef contact (*branch_fn)(const ri_trajectory *T, double z, const contact *c);

static contact local_branch(const ri_trajectory *T, double z, const contact *c)
{
    const double lim = T->r * (1.0 - 1e-12);
    const int side = c->side;
    double a = c->s - RI_LOCAL_DS, b = c->s + RI_LOCAL_DS;
    if (side == RI_SIDE_BEFORE) {
        b = fmin(b, -0.5 * T->S.w);
    } else {
        a = fmax(a, 0.5 * T->S.w);
    }
    a = fmax(a, z - lim);
    b = fmin(b, z + lim);
    return make_contact(T, z, side, newton_min(T, side, z, a, b, c->s), c->j);
}

static double branch_gap(const ri_trajectory *T, branch_fn br, double z, const contact *a,
                         const contact *b)
{
    const contact ca = br(T, z, a), cb = br(T, z, b);
    return ca.f - cb.f;
}

/* Where branch A (best at lo) and branch C (best at hi) cross: Illinois regula falsi. */
static double crossing(const ri_trajectory *T, branch_fn br, double lo, const contact *A,
                       double hi, const contact *C)
{
    double a = lo, b = hi;
    double fa = branch_gap(T, br, a, A, C), fb = branch_gap(T, br, b, A, C);
    if (fa >= 0.0) {
        return a;
    }
    if (fb <= 0.0) {
        return b;
    }
    int last = 0;
    for (int it = 0; it < 200 && b - a > 1e-14 * (1.0 + fabs(a)); it++) {
        double c = b - fb * (b - a) / (fb - fa);
        if (!(c > a && c < b)) {
            c = 0.5 * (a + b);
        }
        const double fc = branch_gap(T, br, c, A, C);
        if (fc == 0.0) {
            return c;
        }
        if (fc < 0.0) {
            a = c;
            fa = fc;
            if (last < 0) {
                fb *= 0.5;
            }
            last = -1;
        } else {
            b = c;
            fb = fc;
            if (last > 0) {
                fa *= 0.5;
            }
            last = 1;
        }
    }
    return 0.5 * (a + b);
}

/* Kink(s) between branch A (best at lo) and C (best at hi); a third branch that undercuts
 * both at the crossing is resolved recursively (single-crossing property of Monge rows). */
/* NOLINTNEXTLINE(misc-no-recursion): bounded, depth < 24 */
static void resolve(builder *B, double lo, const contact *A, double hi, const contact *C,
                    int depth)
{
    const ri_trajectory *T = B->T;
    const double zk = crossing(T, follow, lo, A, hi, C);
    const contact Ak = follow(T, zk, A), Ck = follow(T, zk, C);
    if (same(&Ak, &Ck)) { /* w = 0: the contact passes continuously from rail to rail */
        push(B, zk, &Ck, 0);
        return;
    }
    if (depth < 24) {
        const contact M = global_min(T, zk);
        if (!same(&M, &Ak) && !same(&M, &Ck) && M.f < fmin(Ak.f, Ck.f) - RI_TOL_F) {
            resolve(B, lo, A, zk, &M, depth + 1);
            const contact Mk = follow(T, zk, &M);
            if (B->n && B->v[B->n - 1].z < zk) {
                push(B, zk, &Mk, 0);
            }
            resolve(B, zk, &M, hi, C, depth + 1);
            return;
        }
    }
    push(B, zk, &Ak, 1);
    push(B, zk, &Ck, 1);
}

/* One base node: continue the current branch, or jump (with a located kink) to the basin of
 * the discrete global minimum when that is strictly lower. */
static void sweep_node(builder *B, double z, size_t jg)
{
    const ri_trajectory *T = B->T;
    const contact A = follow(T, z, &B->v[B->n - 1].c);
    const contact G = T->convex ? convex_min(T, z, A.s) : refine(T, z, jg);
    if (same(&A, &G) || G.f >= A.f - RI_TOL_F) {
        push(B, z, &A, 0);
        return;
    }
    double popped[RI_MAX_POP];
    size_t np = 0;
    while (B->n > 1 && np < RI_MAX_POP && !B->v[B->n - 1].kink) {
        const bnode *L = &B->v[B->n - 1];
        const contact Gl = follow(T, L->z, &G);
        if (same(&Gl, &L->c) || Gl.f >= L->c.f - RI_TOL_F) {
            break;
        }
        popped[np++] = L->z; /* G was already lower there: that node was misjudged */
        B->n--;
    }
    const bnode L = B->v[B->n - 1];
    resolve(B, L.z, &L.c, z, &G, 0);
    while (np > 0) {
        const double zp = popped[--np];
        if (zp > B->v[B->n - 1].z) {
            const contact c = follow(T, zp, &G);
            push(B, zp, &c, 0);
        }
    }
    push(B, z, &G, 0);
}

/* ---- grids ---- */

typedef struct dvec {
    double *v;
    size_t n, cap;
} dvec;

static int dvec_push(dvec *a, double x)
{
    if (a->n == a->cap) {
        const size_t cap = a->cap ? 2 * a->cap : 1024;
        double *v = realloc(a->v, cap * sizeof *v);
        if (!v) {
            return -1;
        }
        a->v = v;
        a->cap = cap;
    }
    a->v[a->n++] = x;
    return 0;
}

/* Uniform points on [a, b] with spacing <= h, both ends included, merged with the sorted
 * extra points inside [a, b]; duplicates closer than 1e-9 m are dropped. */
static int grid_merge(dvec *out, size_t first, double a, double b, double h, const double *ex,
                      size_t nex)
{
    const size_t m = b > a ? (size_t)ceil((b - a) / h) : 0;
    size_t k = 0, e = 0;
    int last_extra = 0;
    while (e < nex && ex[e] < a) {
        e++;
    }
    while (k <= m || (e < nex && ex[e] <= b)) {
        const double u = k <= m ? (k == m ? b : a + (b - a) * (double)k / (double)m) : INFINITY;
        const int extra = e < nex && ex[e] <= b && ex[e] < u;
        const double x = extra ? ex[e++] : (k++, u);
        if (out->n <= first || x > out->v[out->n - 1] + 1e-9) {
            if (dvec_push(out, x)) {
                return -1;
            }
            last_extra = extra;
        } else if (extra && !last_extra) { /* a special point replaces a uniform one */
            out->v[out->n - 1] = x;
            last_extra = 1;
        }
    }
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* z = s + r sin(atan y'(s)): where a tangent contact at s puts the wheel centre (eq. 1) */
static double tangent_image(const ri_trajectory *T, int side, double s)
{
    double y, yp, ypp;
    ri_surface_eval(&T->S, side, s, &y, &yp, &ypp);
    return s + T->r * yp / sqrt(1.0 + yp * yp);
}

/* The surface's special points on one side (corner, dip end, knots), sorted. */
static int side_breaks(const ri_trajectory *T, int side, dvec *out)
{
    const ri_surface *S = &T->S;
    const double corner = side == RI_SIDE_BEFORE ? -0.5 * S->w : 0.5 * S->w;
    if (S->type == RI_JOINT_PROFILE) {
        const size_t k0 = side == RI_SIDE_BEFORE ? 0 : S->nl;
        const size_t k1 = side == RI_SIDE_BEFORE ? S->nl : S->n;
        if (side == RI_SIDE_AFTER && dvec_push(out, corner)) {
            return -1;
        }
        for (size_t k = k0; k < k1; k++) {
            if (dvec_push(out, S->z[k])) {
                return -1;
            }
        }
        return side == RI_SIDE_BEFORE ? dvec_push(out, corner) : 0;
    }
    const double Lend = side == RI_SIDE_BEFORE ? -S->L : S->L;
    if (S->d > 0.0 && side == RI_SIDE_BEFORE && dvec_push(out, Lend)) {
        return -1;
    }
    if (dvec_push(out, corner)) {
        return -1;
    }
    return S->d > 0.0 && side == RI_SIDE_AFTER ? dvec_push(out, Lend) : 0;
}

/* Samples on [a, b]: every break point, and each stretch between consecutive breaks cut
 * into max(nmin, ceil(length / RI_DS)) equal pieces (a profile's knot intervals get at
 * least RI_SUB pieces so that the basins of a bumpy profile show in the samples). */
static int subdivide(dvec *out, double a, double b, const double *br, size_t nbr, int nmin)
{
    double prev = a;
    const size_t first = out->n;
    if (dvec_push(out, a)) {
        return -1;
    }
    for (size_t k = 0; k <= nbr; k++) {
        const double next = k < nbr ? br[k] : b;
        if (next <= prev + 1e-9 || next > b) {
            continue;
        }
        const double len = (k == nbr ? b : next) - prev;
        const size_t m_ds = (size_t)ceil(len / RI_DS), m_min = (size_t)ceil(len / RI_DS_MIN);
        const size_t m_sub = (size_t)nmin < m_min ? (size_t)nmin : m_min;
        const size_t m = m_ds > m_sub ? m_ds : m_sub;
        for (size_t i = 1; i <= m; i++) {
            if (dvec_push(out, i == m ? next : prev + len * (double)i / (double)m)) {
                return -1;
            }
        }
        prev = next;
    }
    if (out->v[out->n - 1] < b - 1e-9 || out->n == first + 1) {
        return dvec_push(out, b);
    }
    out->v[out->n - 1] = b; /* a break within 1e-9 of the end: the end itself */
    return 0;
}

/* cb[k] = (max d2g/ds2 on [s_k, s_k+1]) len^2 / 8: g on the interval is at least
 * min(g_k, g_k+1) - cb[k]. y'' is linear (PCHIP) or constant (dip) between samples; the
 * kernel's curvature r^2 / (r^2 - u^2)^(3/2) is bounded for |u| <= U. */
static int dip_bounds(ri_trajectory *T)
{
    T->cb = malloc(T->ns * sizeof *T->cb);
    if (!T->cb) {
        return -1;
    }
    const double u = fmin(T->U, 0.95 * T->r), q = sqrt(T->r * T->r - u * u);
    const double kmax = T->r * T->r / (q * q * q);
    for (size_t k = 0; k + 1 < T->ns; k++) {
        const double len = T->ss[k + 1] - T->ss[k], e = 1e-9 * len;
        double y, yp, y2a = 0.0, y2b = 0.0;
        if (same_side(T, k, k + 1)) {
            ri_surface_eval(&T->S, T->sside[k], T->ss[k] + e, &y, &yp, &y2a);
            ri_surface_eval(&T->S, T->sside[k], T->ss[k + 1] - e, &y, &yp, &y2b);
        }
        T->cb[k] = 0.125 * len * len * (fmax(fabs(y2a), fabs(y2b)) + kmax) * 1.01 + 1e-15;
    }
    T->cb[T->ns - 1] = 0.0;
    return 0;
}

static int build_samples(ri_trajectory *T, double s_lo, double s_hi)
{
    dvec s = {0}, br = {0};
    size_t n_before = 0;
    int rc = 0;
    for (int side = RI_SIDE_BEFORE; side <= RI_SIDE_AFTER && !rc; side++) {
        br.n = 0;
        const double a = side == RI_SIDE_BEFORE ? s_lo : 0.5 * T->S.w;
        const double b = side == RI_SIDE_BEFORE ? -0.5 * T->S.w : s_hi;
        rc = side_breaks(T, side, &br) ||
             subdivide(&s, a, b, br.v, br.n, T->S.type == RI_JOINT_PROFILE ? RI_SUB : 1);
        if (side == RI_SIDE_BEFORE) {
            n_before = s.n;
        }
    }
    free(br.v);
    if (rc) {
        free(s.v);
        return -1;
    }
    T->ns = s.n;
    T->ss = s.v;
    T->sy = malloc(s.n * sizeof *T->sy);
    T->sside = malloc(s.n);
    if (!T->sy || !T->sside) {
        return -1;
    }
    for (size_t j = 0; j < s.n; j++) {
        const int side = j < n_before ? RI_SIDE_BEFORE : RI_SIDE_AFTER;
        double yp, ypp;
        T->sside[j] = (unsigned char)side;
        ri_surface_eval(&T->S, side, T->ss[j], &T->sy[j], &yp, &ypp);
    }
    return dip_bounds(T);
}

/* Base z nodes on [zlo, zhi]: fine near the gap, coarse far away, plus break images. */
static int build_base(const ri_trajectory *T, double zlo, double zhi, dvec *z)
{
    dvec im = {0}, br = {0};
    int rc = 0;
    for (int side = RI_SIDE_BEFORE; side <= RI_SIDE_AFTER && !rc; side++) {
        br.n = 0;
        rc = side_breaks(T, side, &br);
        double last = -INFINITY;
        for (size_t k = 0; k < br.n && !rc; k++) {
            const double zi = tangent_image(T, side, br.v[k]);
            const int corner = fabs(br.v[k]) == 0.5 * T->S.w;
            if (zi > zlo && zi < zhi && (corner || br.v[k] >= last + RI_IMAGE_DS)) {
                rc = dvec_push(&im, zi);
                last = br.v[k];
            }
        }
    }
    free(br.v);
    if (!rc && im.n) {
        qsort(im.v, im.n, sizeof *im.v, cmp_double);
    }
    const double n0 = fmax(zlo, -0.5 * T->S.w - T->U), n1 = fmin(zhi, 0.5 * T->S.w + T->U);
    rc = rc || grid_merge(z, 0, zlo, n0, RI_H_FAR, im.v, im.n) ||
         grid_merge(z, 0, n0, n1, RI_H_NEAR, im.v, im.n) ||
         grid_merge(z, 0, n1, zhi, RI_H_FAR, im.v, im.n);
    free(im.v);
    return rc;
}

static double hermite(const bnode *a, const bnode *b, double z)
{
    const double h = b->z - a->z, t = (z - a->z) / h;
    const double m0 = h * a->c.slope, m1 = h * b->c.slope, dx = b->c.f - a->c.f;
    const double c2 = 3.0 * dx - 2.0 * m0 - m1, c3 = m0 + m1 - 2.0 * dx;
    return a->c.f + t * (m0 + t * (c2 + t * c3));
}

/* Accept the interval (a, b] if the Hermite cubic matches the exact envelope at its
 * midpoint; else split it, and once it is shorter than RI_KINK_DZ locate the kink the
 * sweep missed (a barrier between two basins finer than the samples). */
/* NOLINTNEXTLINE(misc-no-recursion): bounded, depth <= 61 and the split budget */
static void verify(builder *V, const bnode *a, const bnode *b, int depth)
{
    const ri_trajectory *T = V->T;
    const double mid = 0.5 * (a->z + b->z);
    const contact M = global_min_in(T, mid, a->c.s, b->c.s);
    if (fabs(hermite(a, b, mid) - M.f) <= RI_TOL_VERIFY || depth > 60 || V->budget == 0) {
        push(V, b->z, &b->c, b->kink);
        return;
    }
    if (b->z - a->z < RI_KINK_DZ) {
        const double zk = crossing(T, local_branch, a->z, &a->c, b->z, &b->c);
        const contact Ak = local_branch(T, zk, &a->c), Bk = local_branch(T, zk, &b->c);
        if (!same(&Ak, &Bk) && zk > a->z && zk < b->z) {
            push(V, zk, &Ak, 1);
            push(V, zk, &Bk, 1);
        }
        push(V, b->z, &b->c, b->kink);
        return;
    }
    const bnode m = {mid, M, 0};
    V->budget--;
    verify(V, a, &m, depth + 1);
    verify(V, &m, b, depth + 1);
}

static void verify_all(builder *V, const builder *B)
{
    push(V, B->v[0].z, &B->v[0].c, B->v[0].kink);
    for (size_t i = 1; i < B->n && !V->fail; i++) {
        const bnode *a = &B->v[i - 1], *b = &B->v[i];
        if (b->z == a->z) {
            push(V, b->z, &b->c, b->kink); /* the two sides of a kink */
        } else {
            verify(V, a, b, 0);
        }
    }
}

static int sweep(ri_trajectory *T, const dvec *z)
{
    /* the discrete row minima of the samples (a convex-sided surface needs none) */
    size_t *arg = calloc(z->n, sizeof *arg);
    builder B = {T, NULL, 0, 0, 0, 0};
    if (!arg) {
        return -1;
    }
    if (!T->convex) {
        dc_argmin(T, z->v, arg, 0, z->n, 0, T->ns - 1);
    }
    const contact c0 = T->convex ? convex_min(T, z->v[0], z->v[0]) : refine(T, z->v[0], arg[0]);
    push(&B, z->v[0], &c0, 0);
    for (size_t i = 1; i < z->n && !B.fail; i++) {
        sweep_node(&B, z->v[i], arg[i]);
    }
    free(arg);
    builder V = {T, NULL, 0, 0, B.fail, 64 * B.n + 100000};
    if (!B.fail) {
        verify_all(&V, &B);
    }
    V.fail |= V.n < 2;
    free(B.v);
    B = V;
    if (B.fail) { /* before allocating: B.n may be 0 and malloc(0) may return NULL */
        free(B.v);
        return -1;
    }
    T->nn = B.n;
    T->nz = malloc(B.n * sizeof *T->nz);
    T->nx = malloc(B.n * sizeof *T->nx);
    T->nd = malloc(B.n * sizeof *T->nd);
    T->ncs = malloc(B.n * sizeof *T->ncs);
    T->kz = malloc((B.n / 2 + 1) * sizeof *T->kz);
    if (!T->nz || !T->nx || !T->nd || !T->ncs || !T->kz) {
        free(B.v);
        return -1;
    }
    T->nk = 0;
    for (size_t i = 0; i < B.n; i++) {
        T->nz[i] = B.v[i].z;
        T->nx[i] = B.v[i].c.f;
        T->nd[i] = B.v[i].c.slope;
        T->ncs[i] = B.v[i].c.s;
        if (B.v[i].kink && i + 1 < B.n && B.v[i + 1].kink && B.v[i + 1].z == B.v[i].z) {
            T->kz[T->nk++] = B.v[i].z;
            i++;
            T->nz[i] = B.v[i].z;
            T->nx[i] = B.v[i].c.f;
            T->nd[i] = B.v[i].c.slope;
            T->ncs[i] = B.v[i].c.s;
        }
    }
    free(B.v);
    return 0;
}

/* Bisection for the edge of the disturbed stretch between a quiet z and a disturbed one. */
static double departure(const ri_trajectory *T, size_t iq, size_t il, double far)
{
    double quiet = T->nz[iq], loud = T->nz[il];
    const double s_lo = fmin(T->ncs[iq], T->ncs[il]), s_hi = fmax(T->ncs[iq], T->ncs[il]);
    for (int it = 0; it < 36; it++) { /* 25 mm / 2^36 < 1e-12 m */
        const double mid = 0.5 * (quiet + loud);
        if (fabs(global_min_in(T, mid, s_lo, s_hi).f - far) > RI_TOL_FAR) {
            loud = mid;
        } else {
            quiet = mid;
        }
    }
    return 0.5 * (quiet + loud);
}

static void find_extent(ri_trajectory *T)
{
    size_t i0 = 0, i1 = T->nn;
    while (i0 < T->nn && fabs(T->nx[i0]) <= RI_TOL_FAR) {
        i0++;
    }
    while (i1 > 0 && fabs(T->nx[i1 - 1] - T->x_end) <= RI_TOL_FAR) {
        i1--;
    }
    if (i0 == T->nn || i1 == 0) { /* nothing happens (x_o = 0 everywhere) */
        T->z_begin = T->z_end = 0.0;
        return;
    }
    T->z_begin = i0 == 0 ? T->nz[0] : departure(T, i0 - 1, i0, 0.0);
    T->z_end = i1 == T->nn ? T->nz[T->nn - 1] : departure(T, i1, i1 - 1, T->x_end);
}

static int copy_profile(ri_trajectory *T, const ri_joint *j)
{
    const size_t n = j->profile_n;
    T->pz = malloc(n * sizeof *T->pz);
    T->py = malloc(n * sizeof *T->py);
    T->pm = malloc(n * sizeof *T->pm);
    if (!T->pz || !T->py || !T->pm) {
        return -1;
    }
    memcpy(T->pz, j->profile_z, n * sizeof *T->pz);
    memcpy(T->py, j->profile_y, n * sizeof *T->py);
    ri_joint jc = *j;
    jc.profile_z = T->pz;
    jc.profile_y = T->py;
    ri_surface_init(&T->S, &jc, NULL);
    const size_t nl = T->S.nl;
    for (size_t k = 0; k < n; k++) {
        const int before = k < nl;
        const size_t off = before ? 0 : nl, m = before ? nl : n - nl;
        T->pm[k] = ri_pchip_slope(T->pz + off, T->py + off, m, k - off, before, !before);
    }
    T->S.m = T->pm;
    return 0;
}

static int build(ri_trajectory *T, const ri_joint *j)
{
    if (j->type == RI_JOINT_PROFILE) {
        if (copy_profile(T, j)) {
            return -1;
        }
    } else {
        ri_surface_init(&T->S, j, NULL);
    }
    const ri_surface *S = &T->S;
    double ymin, ymax;
    ri_surface_range(S, &ymin, &ymax);
    T->U = 1.02 * sqrt(2.0 * T->r * (ymax - ymin + kern(0.5 * S->w, T->r))) + 2.0 * RI_DS;
    double zA = -0.5 * S->w, zB = 0.5 * S->w;
    if (S->type == RI_JOINT_PROFILE) {
        zA = S->z[0];
        zB = S->z[S->n - 1];
    } else if (S->d > 0.0) {
        zA = -S->L;
        zB = S->L;
    }
    const double zlo = zA - T->U, zhi = zB + T->U;
    T->x_end = -S->h;
    T->s_lo = zlo - T->U;
    T->s_hi = zhi + T->U;
    T->convex = S->type != RI_JOINT_PROFILE;
    if (!T->convex && build_samples(T, T->s_lo, T->s_hi)) {
        return -1;
    }
    dvec z = {0};
    const int rc = build_base(T, zlo, zhi, &z) || sweep(T, &z);
    free(z.v);
    if (rc) {
        return -1;
    }
    find_extent(T);
    return 0;
}

int ri_trajectory_new(const ri_joint *j, double r, ri_trajectory **out, ri_error *err)
{
    if (!out) {
        return ri_error_set(err, RI_ERR_NULL, "output trajectory pointer is NULL");
    }
    *out = NULL;
    const int rc = ri_joint_check(j, err);
    if (rc) {
        return rc;
    }
    if (!(isfinite(r) && r >= RI_JOINT_R_MIN && r <= RI_JOINT_R_MAX)) {
        return ri_error_set(err, RI_ERR_INPUT, "wheel radius r must be in [%g, %g] m (got %g)",
                            RI_JOINT_R_MIN, RI_JOINT_R_MAX, r);
    }
    ri_trajectory *T = calloc(1, sizeof *T);
    if (!T) {
        return ri_error_set(err, RI_ERR_NOMEM, "out of memory for the trajectory");
    }
    T->r = r;
    if (build(T, j)) {
        ri_trajectory_free(&T);
        return ri_error_set(err, RI_ERR_NOMEM, "out of memory building the trajectory");
    }
    *out = T;
    return RI_OK;
}

void ri_trajectory_free(ri_trajectory **p)
{
    if (!p || !*p) {
        return;
    }
    ri_trajectory *T = *p;
    free(T->pz);
    free(T->py);
    free(T->pm);
    free(T->ss);
    free(T->sy);
    free(T->sside);
    free(T->cb);
    free(T->nz);
    free(T->nx);
    free(T->nd);
    free(T->ncs);
    free(T->kz);
    free(T);
    *p = NULL;
}

/* interval i with nz[i] <= z < nz[i+1]; the cursor makes monotone sweeps O(1) */
static size_t locate(const ri_trajectory *T, double z, const size_t *cursor)
{
    size_t i = cursor && *cursor + 1 < T->nn ? *cursor : 0;
    for (int steps = 0; steps < 8; steps++) {
        if (z < T->nz[i]) {
            i--;
        } else if (z >= T->nz[i + 1]) {
            i++;
        } else {
            return i;
        }
    }
    size_t lo = 0, hi = T->nn; /* first node > z */
    while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if (T->nz[mid] <= z) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo - 1;
}

/* The cubic of node interval i in t = (z - nz[i]) / h: nx[i] + t (m0 + t (c2 + t c3)). */
static void node_cubic(const ri_trajectory *T, size_t i, double *h, double *m0, double *c2,
                       double *c3)
{
    *h = T->nz[i + 1] - T->nz[i];
    const double x0 = T->nx[i], x1 = T->nx[i + 1], m1 = *h * T->nd[i + 1];
    const double dx = x1 - x0;
    *m0 = *h * T->nd[i];
    *c2 = 3.0 * dx - 2.0 * *m0 - m1;
    *c3 = *m0 + m1 - 2.0 * dx;
}

double ri_trajectory_eval(const ri_trajectory *T, double z, double *slope, size_t *cursor)
{
    if (!(z >= T->nz[0])) {
        if (slope) {
            *slope = 0.0;
        }
        return 0.0;
    }
    if (z >= T->nz[T->nn - 1]) {
        if (slope) {
            *slope = 0.0;
        }
        return T->x_end;
    }
    const size_t i = locate(T, z, cursor);
    if (cursor) {
        *cursor = i;
    }
    double h, m0, c2, c3;
    node_cubic(T, i, &h, &m0, &c2, &c3);
    const double t = (z - T->nz[i]) / h;
    if (slope) {
        *slope = (m0 + t * (2.0 * c2 + 3.0 * t * c3)) / h;
    }
    return T->nx[i] + t * (m0 + t * (c2 + t * c3));
}

void ri_trajectory_piece_at(const ri_trajectory *T, double z, size_t *cursor,
                            ri_trajectory_piece *p)
{
    const size_t n = T->nn;
    if (!(z >= T->nz[0]) || z >= T->nz[n - 1]) {
        const int before = !(z >= T->nz[0]);
        *p = (ri_trajectory_piece){before ? -DBL_MAX : T->nz[n - 1],
                                   before ? T->nz[0] : DBL_MAX,
                                   0.0,
                                   before ? 0.0 : T->x_end,
                                   0.0,
                                   0.0,
                                   0.0};
        return;
    }
    const size_t i = locate(T, z, cursor);
    if (cursor) {
        *cursor = i;
    }
    double h;
    p->z0 = T->nz[i];
    p->z1 = T->nz[i + 1];
    p->x0 = T->nx[i];
    node_cubic(T, i, &h, &p->c1, &p->c2, &p->c3);
    p->inv_h = 1.0 / h;
}

void ri_trajectory_table_range(const ri_trajectory *T, double *z_lo, double *z_hi)
{
    *z_lo = T->nz[0];
    *z_hi = T->nz[T->nn - 1];
}

size_t ri_trajectory_kinks(const ri_trajectory *T, const double **z)
{
    *z = T->kz;
    return T->nk;
}

void ri_trajectory_extent(const ri_trajectory *T, double *z_begin, double *z_end,
                          double *x_o_end)
{
    if (z_begin) {
        *z_begin = T->z_begin;
    }
    if (z_end) {
        *z_end = T->z_end;
    }
    if (x_o_end) {
        *x_o_end = T->x_end;
    }
}

double ri_trajectory_contact(const ri_trajectory *T, double z)
{
    if (z <= T->s_lo + T->U || z >= T->s_hi - T->U) {
        return z; /* far field: the rail is level, contact right below the centre */
    }
    if (z < T->nz[0] || z >= T->nz[T->nn - 1]) {
        return global_min(T, z).s;
    }
    const size_t i = locate(T, z, NULL);
    return global_min_in(T, z, T->ncs[i], T->ncs[i + 1]).s;
}
