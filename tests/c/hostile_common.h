/* hostile_common.h: what the hostile-input drivers share (tests/backends/test_hostile_inputs.py).
 *
 * A seeded xorshift64* generator, the pool of hostile numbers, the finiteness checks and the
 * violation counter. Everything is static: each driver is one translation unit.
 */
#ifndef HOSTILE_COMMON_H
#define HOSTILE_COMMON_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HD_DENORMAL_MIN 4.9406564584124654e-324 /* DBL_TRUE_MIN, spelled for C99 */

/* ---- deterministic PRNG: xorshift64* ------------------------------------------------------- */
static uint64_t hd_state = 0x9E3779B97F4A7C15ULL;

static void hd_seed(uint64_t seed) {
    hd_state = seed * 0x9E3779B97F4A7C15ULL + 0x2545F4914F6CDD1DULL;
    if (hd_state == 0) hd_state = 1;
}

static uint64_t hd_next(void) {
    hd_state ^= hd_state >> 12;
    hd_state ^= hd_state << 25;
    hd_state ^= hd_state >> 27;
    return hd_state * 0x2545F4914F6CDD1DULL;
}

static double hd_uniform(void) { /* [0, 1) */
    return (double)(hd_next() >> 11) * (1.0 / 9007199254740992.0);
}

static double hd_range(double lo, double hi) { return lo + (hi - lo) * hd_uniform(); }

static int hd_int(int n) { /* [0, n) */
    return (int)(hd_next() % (uint64_t)n);
}

static int hd_chance(double p) { return hd_uniform() < p; }

static double hd_normal(void) { /* Box-Muller */
    double u = hd_uniform(), v = hd_uniform();
    if (u < 1e-300) u = 1e-300;
    return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}

/* ---- hostile numbers ------------------------------------------------------------------------ */
static double hd_hostile(void) {
    switch (hd_int(16)) {
    case 0: return NAN;
    case 1: return -NAN;
    case 2: return INFINITY;
    case 3: return -INFINITY;
    case 4: return 1e300;
    case 5: return -1e300;
    case 6: return DBL_MAX;
    case 7: return -DBL_MAX;
    case 8: return HD_DENORMAL_MIN;
    case 9: return -HD_DENORMAL_MIN;
    case 10: return 1e-310; /* denormal */
    case 11: return DBL_MIN;
    case 12: return -0.0;
    case 13: return 1e30;
    case 14: return -1e150;
    default: return NAN;
    }
}

static int hd_all_finite(const double *x, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) return 0;
    }
    return 1;
}

static int hd_all_zero(const double *x, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (x[i] != 0.0) return 0;
    }
    return 1;
}

/* ---- parameters: the ranges set_params demands, and values in and out of them ------------- */
/* A parameter's range, from itasc_spec/ranges.py via the layout header: every element finite in
 * [lo, hi]; HD_R_OPEN: lo itself refused; HD_R_PER_PERIOD: hi bounds x * period (kp);
 * HD_R_COMPLIANCE: a 6x6 (column-major) whose elements off the diagonal lie in [-hi, hi];
 * HD_R_ANY: not a parameter, any finite value. */
#define HD_R_OPEN 1
#define HD_R_PER_PERIOD 2
#define HD_R_COMPLIANCE 4
#define HD_R_ANY 8

typedef struct {
    double lo, hi;
    int flags;
} hd_interval;

static double range_lo(const hd_interval *r, int k) {
    return (r->flags & HD_R_COMPLIANCE) && k % 6 != k / 6 ? -r->hi : r->lo;
}

static double range_hi(const hd_interval *r, double period) {
    return (r->flags & HD_R_PER_PERIOD) ? r->hi / period : r->hi;
}

/* would element k (column-major) of a parameter with range r take x (with this period)? */
static int value_valid(double x, const hd_interval *r, int k, double period) {
    if (!isfinite(x)) return 0;
    if (r->flags & HD_R_ANY) return 1;
    if (x < range_lo(r, k) || ((r->flags & HD_R_OPEN) && x == r->lo)) return 0;
    return (r->flags & HD_R_PER_PERIOD) ? x * period <= r->hi : x <= r->hi;
}

/* an in-range value near d (the spec's) for element k, log-uniform around it */
static double valid_value(double d, const hd_interval *r, int k, double period) {
    double lo = range_lo(r, k), hi = range_hi(r, period), x;
    if (r->flags & HD_R_ANY) return d + 1e-4 * hd_normal();
    if (lo == 0.0 && hi == 1.0 && !(r->flags & HD_R_COMPLIANCE)) { /* a mode weight */
        switch (hd_int(3)) {
        case 0: return 0.0;
        case 1: return 1.0;
        default: return hd_uniform();
        }
    }
    if (lo <= 0.0 && hd_chance(0.2)) return 0.0 >= lo && !(r->flags & HD_R_OPEN) ? 0.0 : hi;
    x = (d > 0.0 ? d : (hi < 1.0 ? hi : 1.0)) * exp(0.7 * hd_normal());
    if (x > hi) x = hi * hd_range(0.5, 1.0);
    if (x < lo || ((r->flags & HD_R_OPEN) && x <= lo)) x = lo > 0.0 ? lo * hd_range(1.0, 2.0) : hi;
    return x;
}

/* an extreme but in-range value: an end of the range or next to it */
static double extreme_value(const hd_interval *r, int k, double period) {
    double lo = range_lo(r, k), hi = range_hi(r, period);
    if (r->flags & HD_R_ANY) {
        static const double finite[] = {1e300, -1e300, DBL_MAX, -DBL_MAX, 1e-310, -1e150};
        return finite[hd_int(6)];
    }
    switch (hd_int(4)) {
    case 0: return (r->flags & HD_R_OPEN) ? nextafter(lo, INFINITY) : lo;
    case 1: return lo == 0.0 && !(r->flags & HD_R_OPEN) ? -0.0 : nextafter(lo, INFINITY);
    case 2: return (r->flags & HD_R_PER_PERIOD) ? nextafter(hi, 0.0) : hi;
    default: return nextafter(hi, -INFINITY);
    }
}

/* an out-of-range value for element k: not finite, or just or far beyond an end */
static double invalid_value(const hd_interval *r, int k, double period) {
    static const double nonfinite[] = {NAN, -NAN, INFINITY, -INFINITY};
    double lo = range_lo(r, k), hi = range_hi(r, period);
    if ((r->flags & HD_R_ANY) || hd_chance(0.3)) return nonfinite[hd_int(4)];
    switch (hd_int(6)) {
    case 0: return (r->flags & HD_R_OPEN) ? lo : nextafter(lo, -INFINITY);
    case 1: return lo - fabs(lo) - 1.0;
    case 2: return -DBL_MAX;
    case 3: return nextafter(hi, INFINITY) * (1.0 + 4.0 * DBL_EPSILON);
    case 4: return hi * 10.0 + 1.0;
    default: return lo > 0.0 ? lo * 1e-300 : DBL_MAX; /* a denormal floor breaker, or huge */
    }
}

/* 1 if some |v[i]| is above max[i] (the VELOCITY_LIMIT rule; max may be HUGE_VAL) */
static int hd_exceeds(const double *v, const double *max, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (fabs(v[i]) > max[i]) return 1;
    }
    return 0;
}

/* 1 if some v[i] is outside [lo[i], hi[i]] (the JOINT_LIMIT rule; +-HUGE_VAL: none) */
static int hd_outside(const double *v, const double *lo, const double *hi, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (v[i] < lo[i] || v[i] > hi[i]) return 1;
    }
    return 0;
}

/* ---- violations: counted, the first few described on stderr --------------------------------- */
static long hd_violations = 0;
static long hd_step_index = -1;

static void hd_violation(const char *what, int status) {
    ++hd_violations;
    if (hd_violations <= 20) {
        fprintf(stderr, "VIOLATION at step %ld (status %d): %s\n", hd_step_index, status, what);
    }
}

#define HD_CHECK(cond, what, status)                                                           \
    do {                                                                                       \
        if (!(cond)) hd_violation(what, status);                                               \
    } while (0)

#endif /* HOSTILE_COMMON_H */
