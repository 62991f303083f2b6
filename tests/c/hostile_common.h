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
#define HD_FINITE 0     /* any finite */
#define HD_UNIT 1       /* [0, 1] */
#define HD_NONNEG 2     /* >= 0 */
#define HD_POS 3        /* > 0 */
#define HD_COMPLIANCE 4 /* finite, diagonal >= 0 (a 6x6 compliance, column-major) */

static int value_valid(double x, int check) {
    if (!isfinite(x)) return 0;
    switch (check) {
    case HD_UNIT: return x >= 0.0 && x <= 1.0;
    case HD_NONNEG: return x >= 0.0;
    case HD_POS: return x > 0.0;
    default: return 1; /* HD_COMPLIANCE: the diagonal is checked by compliance_valid */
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

/* element k of a 6x6 compliance (column-major) with value x: finite, and >= 0 on the diagonal */
static int compliance_valid(int k, double x) { return isfinite(x) && (k % 6 != k / 6 || x >= 0.0); }

/* an in-range value of a parameter whose spec value is d */
static double valid_value(double d, int check) {
    double scale = d > 0.0 ? d : 1.0;
    switch (check) {
    case HD_UNIT:
        switch (hd_int(3)) {
        case 0: return 0.0;
        case 1: return 1.0;
        default: return hd_uniform();
        }
    case HD_NONNEG: return hd_chance(0.2) ? 0.0 : scale * exp(hd_normal());
    case HD_POS: return scale * exp(0.7 * hd_normal());
    default: return d + 1e-4 * hd_normal();
    }
}

/* an extreme but in-range value */
static double extreme_value(int check) {
    static const double nonneg[] = {0.0, -0.0, HD_DENORMAL_MIN, 1e-310, 1e300, DBL_MAX};
    static const double pos[] = {HD_DENORMAL_MIN, 1e-310, DBL_MIN, 1e-300, 1e300, DBL_MAX};
    static const double finite[] = {1e300, -1e300, DBL_MAX, -DBL_MAX, 1e-310, -1e150};
    switch (check) {
    case HD_UNIT: return hd_chance(0.5) ? -0.0 : 1.0;
    case HD_NONNEG: return nonneg[hd_int(6)];
    case HD_POS: return pos[hd_int(6)];
    default: return finite[hd_int(6)];
    }
}

/* an out-of-range value for a parameter of kind check */
static double invalid_value(int check) {
    switch (hd_int(check == HD_FINITE ? 1 : 2)) {
    case 0: {
        static const double nonfinite[] = {NAN, -NAN, INFINITY, -INFINITY};
        return nonfinite[hd_int(4)];
    }
    default:
        switch (check) {
        case HD_UNIT: {
            static const double v[] = {-HD_DENORMAL_MIN, 1.0 + DBL_EPSILON, -0.5, 2.0, 1e300,
                                       -DBL_MAX};
            return v[hd_int(6)];
        }
        case HD_NONNEG: {
            static const double v[] = {-HD_DENORMAL_MIN, -1e-310, -1.0, -1e300, -DBL_MAX};
            return v[hd_int(5)];
        }
        default: {
            static const double v[] = {0.0, -0.0, -HD_DENORMAL_MIN, -1.0, -DBL_MAX};
            return v[hd_int(5)];
        }
        }
    }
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
