/* hostile_driver.c: the generated C capsule (NAME_init / _set_params / _set_state / _step) under
 * hostile inputs; tests/backends/test_hostile_inputs.py builds it with ASan + UBSan and plain for
 * valgrind.
 *
 * usage: hostile_driver SEED N_STEPS
 *
 * hostile_layout.h (written by the test next to the generated NAME.h) names the controller's
 * types and functions (HD_*), lists the members of its params, inputs and outputs structs with
 * their offsets and the range set_params demands of each, the spec's warm start, and special
 * joint configurations (nominal, stretched arm, gimbal locks, ...).
 *
 * Episodes of 1..200 steps, each from a fresh NAME_init at a q0 that is regular, near or at a
 * special configuration, far from nominal or huge, with random but valid parameters (w exactly 0
 * or 1 or random, extreme but in-range gains, weights, periods, compliances), also hostile ones
 * (refused by init and by set_params, old parameters kept). In an episode the measured q tracks
 * the command, sweeps through a special configuration, or jumps at random; random input elements
 * are replaced by NaN, +-Inf, +-1e300, +-DBL_MAX, denormals, -0.
 *
 * Checked after every step: the status is out->status, has INVALID_PARAMS exactly when
 * c->params (written here directly, as an integrator could) is out of range, NONFINITE_INPUT
 * exactly when an input is not finite (then alone), otherwise exactly the bits of the inputs
 * outside their plausible ranges (HD_IN_LO .. HD_IN_HI, from the manifest's signal table) and of
 * INVALID_PARAMS, alone, or, if there are none, IMPLAUSIBLE_SETPOINT and IMPLAUSIBLE_RATE
 * exactly when a finite A (and C_y) show a force set-point demanding joint torques beyond
 * HD_TAU_MAX or a set-point rate beyond sum_j |A_ij| QDOT_IMPLAUSIBLE_j (recomputed here), and
 * CONTACT_LOST on a taken step exactly when some ydot_cut is not zero; with none of the HOLDS bits
 * every output is finite and the state is the step's q_cmd and chi_f; with one, q_cmd is the
 * previous command bit for bit, qdot_d and ydot_d are zero, chi_f is the previous state and the
 * state did not change. Prints "key value" lines (counts per status bit, ...) and exits 1 if any
 * check failed.
 */
#include "hostile_common.h"

typedef struct {
    const char *name;
    size_t offset;
    int size;
    hd_interval range;
} hd_field;

#include "hostile_layout.h"

static long extreme_params = 0; /* parameter sets with an extreme in-range value */

#define N_PARAM_FIELDS ((int)(sizeof HD_PARAM_FIELDS / sizeof HD_PARAM_FIELDS[0]))
#define N_INPUT_FIELDS ((int)(sizeof HD_INPUT_FIELDS / sizeof HD_INPUT_FIELDS[0]))
#define N_OUTPUT_FIELDS ((int)(sizeof HD_OUTPUT_FIELDS / sizeof HD_OUTPUT_FIELDS[0]))
#define N_INPUT_DOUBLES ((int)(sizeof(HD_INPUTS) / sizeof(double)))

static double *member(void *base, const hd_field *f) {
    return (double *)((char *)base + f->offset);
}

static int params_valid(const HD_PARAMS *p) {
    int i, j;
    for (i = 0; i < N_PARAM_FIELDS; ++i) {
        const double *x = member((void *)p, &HD_PARAM_FIELDS[i]);
        for (j = 0; j < HD_PARAM_FIELDS[i].size; ++j) {
            if (!value_valid(x[j], &HD_PARAM_FIELDS[i].range, j, p->period)) return 0;
        }
    }
    return 1;
}

/* random in-range parameters around the spec's (30 %: the spec's own); a 6x6 compliance kept,
 * diagonal (SPD) or arbitrary (not symmetric, indefinite: in range for the capsule if its
 * diagonal is >= 0); in 15 % one element extreme (an end of its range or next to it). kp is
 * drawn after the period, against which its range is. */
static void random_params(HD_PARAMS *p) {
    int i, j, pass;
    *p = HD_DEFAULT_PARAMS();
    if (hd_chance(0.3)) return;
    for (pass = 0; pass < 2; ++pass) {
        for (i = 0; i < N_PARAM_FIELDS; ++i) {
            const hd_field *f = &HD_PARAM_FIELDS[i];
            double *x = member(p, f);
            if (((f->range.flags & HD_R_PER_PERIOD) != 0) != (pass == 1)) continue;
            if (f->range.flags & HD_R_COMPLIANCE) {
                int kind = hd_int(10);
                if (kind < 5) continue; /* the spec's */
                for (j = 0; j < 36; ++j) x[j] = 0.0;
                for (j = 0; j < 6; ++j) x[7 * j] = pow(10.0, hd_range(-6.0, -2.0));
                if (kind == 9) {
                    for (j = 0; j < 36; ++j) {
                        x[j] = hd_range(-1.0, 1.0) * pow(10.0, hd_range(-6, 0));
                    }
                }
                continue;
            }
            if (f->range.hi != 1.0 && hd_chance(0.5)) continue; /* w: always drawn */
            for (j = 0; j < f->size; ++j) x[j] = valid_value(x[j], &f->range, j, p->period);
        }
    }
    if (hd_chance(0.15)) {
        const hd_field *f = &HD_PARAM_FIELDS[hd_int(N_PARAM_FIELDS)];
        j = hd_int(f->size);
        member(p, f)[j] = extreme_value(&f->range, j, p->period);
        ++extreme_params;
    }
}

/* p with 1..3 random elements replaced by values that are in range or not */
static void mutate_params(HD_PARAMS *p) {
    int k, n = 1 + hd_int(3);
    for (k = 0; k < n; ++k) {
        const hd_field *f = &HD_PARAM_FIELDS[hd_int(N_PARAM_FIELDS)];
        double *x = member(p, f);
        int j = hd_int(f->size);
        x[j] = hd_chance(0.8) ? invalid_value(&f->range, j, p->period) : hd_hostile();
    }
}

/* ---- tallies ---------------------------------------------------------------------------------- */
/* STATUS_BITS, STATUS_NAMES, N_BITS: in the layout header, from the manifest */

static long steps = 0, steps_ok = 0, steps_held = 0, steps_warned = 0, bit_count[N_BITS];
static long init_calls = 0, init_bits[N_BITS], init_refused_params = 0, init_refused_q = 0;
static long set_params_ok = 0, set_params_refused = 0, set_state_ok = 0, set_state_refused = 0;
static long set_params_period = 0; /* in range, refused: not the period init fixed */
static long uninit_steps = 0, uninit_refusals = 0; /* on controllers init never accepted */
static long injected_steps = 0, huge_steps = 0, special_steps = 0, w_zero = 0, w_one = 0;
static long taken_fast = 0, taken_fast_ok = 0;
/* held as implausible alone on inputs of ordinary size (every |x| <= 1e100): with the joint
 * limits on there is none (a set-point rate of DBL_MAX gives an eq. 8 result too large to scale,
 * held so; an inf of a singular solve is also NONFINITE_RESULT; a step whose closure did not
 * converge, from a hostile chi_f state, is held for that) */
static long implausible_moderate = 0;

static int hd_moderate(const double *x, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (!(fabs(x[i]) <= 1e100)) return 0;
    }
    return 1;
}
static long tampered_steps = 0, edge_steps = 0; /* c->params written out of range; inputs at a
                                                 * plausible bound, one double away */
static long episodes = 0, kind_steps[3], kind_held[3], kind_ok[3];
static const char *const KIND_NAMES[] = {"track", "sweep", "jump"};

static void tally(long *counts, int status) {
    int b;
    for (b = 0; b < N_BITS; ++b) {
        if (status & STATUS_BITS[b]) ++counts[b];
    }
}

/* ---- the controller's state, as bytes ------------------------------------------------------- */
typedef struct {
    HD_PARAMS params;
    double q_cmd[HD_NQ];
    double chi_f[HD_NCHI];
} snapshot;

static void take(const HD_CTRL *c, snapshot *s) {
    memcpy(&s->params, &c->params, sizeof s->params);
    HD_GET_STATE(c, s->q_cmd, s->chi_f);
}

static int same(const snapshot *a, const snapshot *b) {
    return memcmp(&a->params, &b->params, sizeof a->params) == 0 &&
           memcmp(a->q_cmd, b->q_cmd, sizeof a->q_cmd) == 0 &&
           memcmp(a->chi_f, b->chi_f, sizeof a->chi_f) == 0;
}

/* ---- parameter and state setters: refused exactly when out of range, nothing changed then --- */
static void try_set_params(HD_CTRL *c) {
    HD_PARAMS *p = malloc(sizeof *p);
    snapshot before, after;
    int status, valid;
    memcpy(p, &c->params, sizeof *p);
    if (hd_chance(0.5)) random_params(p);
    if (hd_chance(0.8)) p->period = c->params.period; /* set_params keeps init's period */
    if (hd_chance(0.7)) mutate_params(p);
    valid = params_valid(p) && p->period == c->params.period;
    set_params_period += params_valid(p) && !valid;
    take(c, &before);
    status = HD_SET_PARAMS(c, p);
    take(c, &after);
    if (valid) {
        ++set_params_ok;
        HD_CHECK(status == HD_OK, "set_params refused in-range parameters", status);
        HD_CHECK(memcmp(&c->params, p, sizeof *p) == 0, "set_params did not copy", status);
        HD_CHECK(memcmp(before.q_cmd, after.q_cmd, sizeof before.q_cmd) == 0 &&
                     memcmp(before.chi_f, after.chi_f, sizeof before.chi_f) == 0,
                 "set_params changed the state", status);
    } else {
        ++set_params_refused;
        HD_CHECK(status == HD_INVALID_PARAMS, "set_params accepted out-of-range parameters",
                 status);
        HD_CHECK(same(&before, &after), "refused set_params changed the controller", status);
    }
    free(p);
}

static void try_set_state(HD_CTRL *c) {
    double q[HD_NQ], chi[HD_NCHI];
    snapshot before, after;
    int i, status, valid;
    HD_GET_STATE(c, q, chi);
    for (i = 0; i < HD_NQ; ++i) q[i] += 1e-3 * hd_normal();
    if (hd_chance(0.7)) {
        if (hd_chance(0.5)) {
            q[hd_int(HD_NQ)] = hd_hostile();
        } else {
            chi[hd_int(HD_NCHI)] = hd_hostile();
        }
    }
    valid = hd_all_finite(q, HD_NQ) && hd_all_finite(chi, HD_NCHI);
    take(c, &before);
    status = HD_SET_STATE(c, q, chi);
    take(c, &after);
    if (valid) {
        ++set_state_ok;
        HD_CHECK(status == HD_OK, "set_state refused a finite state", status);
        HD_CHECK(memcmp(after.q_cmd, q, sizeof q) == 0 && memcmp(after.chi_f, chi, sizeof chi) == 0,
                 "set_state did not copy", status);
    } else {
        ++set_state_refused;
        HD_CHECK(status == HD_NONFINITE_INPUT, "set_state accepted a non-finite state", status);
        HD_CHECK(same(&before, &after), "refused set_state changed the controller", status);
    }
}

/* ---- init ------------------------------------------------------------------------------------- */
static void random_q0(double q0[HD_NQ]) {
    int i, kind = hd_int(20);
    const double *nominal = HD_SPECIAL_Q[0];
    if (kind < 11) { /* near nominal */
        for (i = 0; i < HD_NQ; ++i) q0[i] = nominal[i] + 0.1 * hd_normal();
    } else if (kind < 16) { /* at or near a special configuration */
        const double *s = HD_SPECIAL_Q[hd_int(HD_N_SPECIAL)];
        double eps = hd_chance(0.3) ? 0.0 : pow(10.0, hd_range(-12.0, -2.0));
        for (i = 0; i < HD_NQ; ++i) q0[i] = s[i] + eps * hd_normal();
    } else if (kind < 19) { /* far from nominal, beyond the joint limits too */
        for (i = 0; i < HD_NQ; ++i) q0[i] = hd_range(-6.5, 6.5);
    } else { /* huge but finite */
        for (i = 0; i < HD_NQ; ++i) q0[i] = nominal[i];
        q0[hd_int(HD_NQ)] = hd_chance(0.5) ? 1e300 : -1e150;
    }
}

static int checked_init(HD_CTRL *c, const HD_PARAMS *p, const double q0[HD_NQ]) {
    snapshot before, after;
    int status;
    int valid_p = p == 0 || params_valid(p);
    int valid_q = hd_all_finite(q0, HD_NQ);
    take(c, &before);
    status = HD_INIT(c, p, q0);
    take(c, &after);
    ++init_calls;
    tally(init_bits, status);
    if (!valid_p) {
        ++init_refused_params;
        HD_CHECK(status == HD_INVALID_PARAMS, "init accepted out-of-range parameters", status);
        HD_CHECK(same(&before, &after), "refused init changed the controller", status);
        return status;
    }
    if (!valid_q) {
        ++init_refused_q;
        HD_CHECK(status == HD_NONFINITE_INPUT, "init accepted a non-finite q0", status);
        HD_CHECK(same(&before, &after), "refused init changed the controller", status);
        return status;
    }
    HD_CHECK(!(status & (HD_INVALID_PARAMS | HD_NONFINITE_INPUT)), "init refused", status);
    if (p != 0) {
        HD_CHECK(memcmp(&c->params, p, sizeof *p) == 0, "init did not copy params", status);
    }
    HD_CHECK(memcmp(after.q_cmd, q0, sizeof after.q_cmd) == 0, "init: q_cmd != q0", status);
    if (status & (HD_CLOSURE_NOT_CONVERGED | HD_NONFINITE_RESULT)) {
        HD_CHECK(memcmp(after.chi_f, HD_WARM_START, sizeof after.chi_f) == 0,
                 "init failed but chi_f is not the warm start", status);
    } else {
        HD_CHECK(hd_all_finite(after.chi_f, HD_NCHI), "init: chi_f not finite", status);
    }
    return status;
}

/* ---- the step under test: HD_SABOTAGE breaks it on purpose (the checks' own test) ---------- */
#ifdef HD_SABOTAGE
static int step_under_test(HD_CTRL *c, const HD_INPUTS *in, HD_OUTPUTS *out) {
    int status = HD_STEP(c, in, out);
    if (HD_SABOTAGE == 1 && (status & HD_HOLDS)) {
        out->q_cmd[0] = nextafter(out->q_cmd[0], INFINITY); /* a held step that moved */
    } else if (HD_SABOTAGE == 2 && status == HD_OK) {
        out->y[0] = NAN; /* a non-finite output without a status */
    }
    return status;
}
#else
#define step_under_test HD_STEP
#endif

/* ---- the joint limit handling (issue 11) on a taken step ------------------------------------
 * the saturation mask and task scale are what the status says; with solver.limits: on every
 * |qdot_d| is within its velocity limit, a q_cmd inside its position limits stays inside and
 * one outside does not move further out, and (undamped, A regular, the task scaled) A qdot_d
 * is s ydot_d: the same direction, slower */
static long limits_scaled = 0, limits_saturated = 0, limits_direction = 0;
static double limits_worst_direction = 0.0;

static void limits_checks(const HD_CTRL *c, const snapshot *before, const HD_OUTPUTS *out,
                          int status) {
    int i, saturated = 0;
    double s = out->task_scale;
    for (i = 0; i < HD_NQ; ++i) {
        double m = out->saturation[i];
        HD_CHECK(m == 0.0 || m == 1.0 || m == -1.0, "saturation not -1, 0 or +1", status);
        saturated |= m != 0.0;
    }
    HD_CHECK(s >= 0.0 && s <= 1.0, "task_scale outside [0, 1]", status);
    HD_CHECK(!(status & HD_SATURATED) == !saturated, "SATURATED is not the saturation mask",
             status);
    HD_CHECK(!(status & HD_TASK_SCALED) == !(s != 1.0), "TASK_SCALED is not task_scale < 1",
             status);
    limits_saturated += saturated;
    limits_scaled += s < 1.0;
#if HD_LIMITS
    HD_CHECK(!hd_exceeds(out->qdot_d, HD_QDOT_MAX, HD_NQ), "limits on: |qdot_d| > QDOT_MAX",
             status);
    for (i = 0; i < HD_NQ; ++i) {
        double was = before->q_cmd[i], now = out->q_cmd[i];
        double lo = HD_Q_MIN[i], hi = HD_Q_MAX[i];
        if (was >= lo && was <= hi) {
            HD_CHECK(now >= lo && now <= hi, "limits on: q_cmd left its position limits",
                     status);
        } else {
            HD_CHECK(was < lo ? now >= was && now <= hi : now <= was && now >= lo,
                     "limits on: q_cmd moved further beyond a position limit", status);
        }
    }
    /* undamped and A regular (no SINGULAR_A): eq. 8 achieves ydot_d, A qdot0 = ydot_d; near a
       singular A it does not, and SNS scales what it achieves (checked in Python) */
    if (c->params.damping == 0.0 && s > 0.0 && s < 1.0 && !(status & HD_SINGULAR_A)) {
        /* |A qdot_d - s ydot_d|_1 against s |ydot_d|_1, beyond the rounding of A qdot_d itself:
           1e-13 sqrt(m trace(A W^-1 A^T)) ||qdot_d||_W, the floor model/sns.py accepts */
        double err = 0.0, size = 0.0, a_size = 0.0, q_size = 0.0;
        int r;
        for (i = 0; i < HD_NQ; ++i) {
            q_size += c->params.joint_weights[i] * out->qdot_d[i] * out->qdot_d[i];
        }
        for (r = 0; r < HD_NY; ++r) {
            double aq = 0.0;
            for (i = 0; i < HD_NQ; ++i) {
                double a = out->A[r + HD_NY * i];
                aq += a * out->qdot_d[i];
                a_size += a * a / c->params.joint_weights[i];
            }
            err += fabs(aq - s * out->ydot_d[r]);
            size += s * fabs(out->ydot_d[r]);
        }
        if (size > 0.0) {
            double floor = 1e-13 * sqrt(HD_NY * a_size) * sqrt(q_size);
            double rel = (err > floor ? err - floor : 0.0) / size;
            ++limits_direction;
            if (rel > limits_worst_direction) limits_worst_direction = rel;
            if (rel > 1e-9) {
                fprintf(stderr, "direction: s %.17g err %.3g size %.3g floor %.3g\n", s, err,
                        size, floor);
            }
            HD_CHECK(rel <= 1e-9, "limits on: A qdot_d is not s ydot_d (task distorted)", status);
        }
    }
#else
    HD_CHECK(s == 1.0 && !saturated, "limits off: the task scaled or a joint saturated", status);
#endif
    (void)before;
    (void)c;
}

/* ---- the plausibility of the inputs, recomputed from the manifest's ranges ------------------ */
#define N_IN_DOUBLES ((int)(sizeof HD_IN_LO / sizeof HD_IN_LO[0]))

/* the bits of the finite inputs outside their plausible ranges */
static int expected_input_bits(const HD_INPUTS *in) {
    const double *x = (const double *)in;
    int k, bits = 0;
    for (k = 0; k < N_IN_DOUBLES; ++k) {
        if (x[k] < HD_IN_LO[k] || x[k] > HD_IN_HI[k]) bits |= HD_IN_BIT[k];
    }
    return bits;
}

/* the bits of a computed step's set-points demanding too much through its A and C_y (sums in
 * the model's order); 0 when A is not finite */
static int expected_demand_bits(const HD_INPUTS *in, const HD_OUTPUTS *out) {
    double reach[HD_NY], acc;
    int i, j, bits = 0;
    if (!hd_all_finite(out->A, HD_NY * HD_NQ)) return 0;
    for (i = 0; i < HD_NY; ++i) {
        acc = fabs(out->A[i]) * HD_QDOT_IMPLAUSIBLE[0];
        for (j = 1; j < HD_NQ; ++j) acc = acc + fabs(out->A[i + HD_NY * j]) * HD_QDOT_IMPLAUSIBLE[j];
        reach[i] = acc;
        if (fabs(in->y_d_dot[i]) > reach[i]) bits |= HD_IMPLAUSIBLE_RATE;
        acc = out->C_y[i] * in->tau_y_d_dot[0];
        for (j = 1; j < HD_NY; ++j) acc = acc + out->C_y[i + HD_NY * j] * in->tau_y_d_dot[j];
        if (fabs(acc) > reach[i]) bits |= HD_IMPLAUSIBLE_RATE;
    }
    for (j = 0; j < HD_NQ; ++j) {
        acc = out->A[HD_NY * j] * in->tau_y_d[0];
        for (i = 1; i < HD_NY; ++i) acc = acc + out->A[i + HD_NY * j] * in->tau_y_d[i];
        if (fabs(acc) > HD_TAU_MAX[j]) bits |= HD_IMPLAUSIBLE_SETPOINT;
    }
    return bits;
}

/* ---- one step and its checks ----------------------------------------------------------------- */
static int checked_step(HD_CTRL *c, const HD_INPUTS *in) {
    HD_OUTPUTS *out = malloc(sizeof *out); /* not initialised: valgrind sees unwritten outputs */
    snapshot before, after;
    int status, i, nonfinite_in;
    nonfinite_in = !hd_all_finite((const double *)in, N_INPUT_DOUBLES);
    take(c, &before);
    status = step_under_test(c, in, out);
    take(c, &after);
    ++steps;
    tally(bit_count, status);
    HD_CHECK(status == out->status, "returned status != out->status", status);
    HD_CHECK(status >= 0 && (status & ~HD_ALL_BITS) == 0, "unknown status bits", status);
    HD_CHECK(!(status & HD_NOT_INITIALISED), "NOT_INITIALISED on an initialised controller",
             status);
    HD_CHECK(same(&before, &after) || !(status & HD_HOLDS), "held step changed the state", status);
    HD_CHECK(memcmp(&before.params, &after.params, sizeof before.params) == 0,
             "step changed the parameters", status);
    if (nonfinite_in) {
        HD_CHECK(status == HD_NONFINITE_INPUT, "non-finite input without NONFINITE_INPUT alone",
                 status);
    } else {
        int untrusted = expected_input_bits(in) | (params_valid(&c->params) ? 0 : HD_INVALID_PARAMS);
        HD_CHECK(!(status & HD_NONFINITE_INPUT), "NONFINITE_INPUT on finite inputs", status);
        if (untrusted) {
            HD_CHECK(status == untrusted, "implausible inputs without exactly their bits", status);
            HD_CHECK(isnan(out->y[0]) && isnan(out->a_ratio),
                     "implausible inputs: outputs computed", status);
        } else {
            int measured = HD_IMPLAUSIBLE_MEASUREMENT | HD_INVALID_PARAMS;
            int demand = HD_IMPLAUSIBLE_SETPOINT | HD_IMPLAUSIBLE_RATE;
            HD_CHECK(!(status & measured), "plausible inputs held as implausible", status);
            HD_CHECK((status & demand) == expected_demand_bits(in, out),
                     "IMPLAUSIBLE_SETPOINT/RATE are not exactly the demands through A", status);
        }
    }
    if (status & HD_HOLDS) {
        ++steps_held;
        /* held as implausible and for no other reason (a step whose closure did not converge,
           or whose eq. 8 is not finite, is held for that already) */
        implausible_moderate += (status & HD_IMPLAUSIBLE_RESULT)
                                && !(status & (HD_HOLDS & ~HD_IMPLAUSIBLE_RESULT))
                                && hd_moderate((const double *)in, N_INPUT_DOUBLES);
        HD_CHECK(!(status & (HD_VELOCITY_LIMIT | HD_JOINT_LIMIT | HD_SATURATED | HD_TASK_SCALED |
                             HD_CONTACT_LOST)),
                 "held step with a warning of taken steps", status);
        HD_CHECK(memcmp(out->q_cmd, before.q_cmd, sizeof out->q_cmd) == 0,
                 "held step: q_cmd is not the previous command", status);
        HD_CHECK(hd_all_zero(out->qdot_d, HD_NQ), "held step: qdot_d not zero", status);
        HD_CHECK(hd_all_zero(out->ydot_d, HD_NY), "held step: ydot_d not zero", status);
        HD_CHECK(memcmp(out->chi_f, before.chi_f, sizeof out->chi_f) == 0,
                 "held step: chi_f is not the previous state", status);
    } else {
        for (i = 0; i < N_OUTPUT_FIELDS; ++i) {
            const hd_field *f = &HD_OUTPUT_FIELDS[i];
            if (!hd_all_finite(member(out, f), f->size)) {
                char what[160];
                snprintf(what, sizeof what, "step taken (not held) but output %s not finite",
                         f->name);
                hd_violation(what, status);
            }
        }
        HD_CHECK(memcmp(after.q_cmd, out->q_cmd, sizeof after.q_cmd) == 0,
                 "taken step: state q_cmd != out q_cmd", status);
        HD_CHECK(memcmp(after.chi_f, out->chi_f, sizeof after.chi_f) == 0,
                 "taken step: state chi_f != out chi_f", status);
        HD_CHECK(!(status & HD_VELOCITY_LIMIT) == !hd_exceeds(out->qdot_d, HD_QDOT_MAX, HD_NQ),
                 "taken step: VELOCITY_LIMIT is not exactly |qdot_d| > QDOT_MAX", status);
        HD_CHECK(!(status & HD_JOINT_LIMIT) == !hd_outside(out->q_cmd, HD_Q_MIN, HD_Q_MAX, HD_NQ),
                 "taken step: JOINT_LIMIT is not exactly q_cmd outside Q_MIN..Q_MAX", status);
        HD_CHECK(!hd_exceeds(out->qdot_d, HD_QDOT_IMPLAUSIBLE, HD_NQ),
                 "taken step: a |qdot_d| above QDOT_IMPLAUSIBLE", status);
        limits_checks(c, &before, out, status);
        HD_CHECK(((status & HD_CONTACT_LOST) != 0) == !hd_all_zero(out->ydot_cut, HD_NY),
                 "taken step: CONTACT_LOST is not exactly a ydot_cut != 0", status);
        for (i = 0; i < HD_NQ; ++i) {
            if (fabs(out->qdot_d[i]) > 1e3) {
                ++taken_fast; /* |qdot_d| > 1e3 rad/s taken: finite, so flagged, not held */
                taken_fast_ok += status == HD_OK;
                break;
            }
        }
        if (status == HD_OK) {
            ++steps_ok;
        } else {
            ++steps_warned;
        }
    }
    free(out);
    return status;
}

/* the step inputs: q as given, setpoints around y_ref, sometimes hostile elements */
static int fill_inputs(HD_INPUTS *in, const double q[HD_NQ], const double y_ref[HD_NY],
                       double p_inject) {
    int i, injected = 0;
    for (i = 0; i < HD_NQ; ++i) {
        in->q[i] = q[i];
        in->tau_ext[i] = hd_range(-5.0, 5.0);
    }
    for (i = 0; i < HD_NY; ++i) {
        in->y_d[i] = y_ref[i] + hd_range(-0.05, 0.05);
        in->y_d_dot[i] = hd_range(-0.2, 0.2);
        in->tau_y_d[i] = hd_range(-10.0, 10.0);
        in->tau_y_d_dot[i] = hd_range(-2.0, 2.0);
    }
    if (hd_chance(p_inject)) {
        double *x = (double *)in;
        int k, n = 1 + hd_int(3);
        for (k = 0; k < n; ++k) x[hd_int(N_INPUT_DOUBLES)] = hd_hostile();
        injected = 1;
    } else if (hd_chance(p_inject)) { /* at a plausible bound: one double inside or beyond */
        double *x = (double *)in;
        int k = hd_int(N_IN_DOUBLES), up = hd_chance(0.5);
        double end = up ? HD_IN_HI[k] : HD_IN_LO[k];
        if (isfinite(end)) {
            x[k] = hd_chance(0.5) ? end : nextafter(end, (up ? 1.0 : -1.0) * INFINITY);
            ++edge_steps;
        }
    }
    return injected;
}

/* c->params written out of range directly (not through set_params): every step is held with
 * INVALID_PARAMS, nothing computed; the parameters restored, the controller steps again */
static void tamper_params(HD_CTRL *c, const double q[HD_NQ], const double y_ref[HD_NY]) {
    HD_PARAMS saved = c->params;
    HD_INPUTS *in = malloc(sizeof *in);
    int k, status;
    mutate_params(&c->params);
    c->params.period = saved.period;
    for (k = 0; k < 3 && !params_valid(&c->params); ++k) {
        (void)fill_inputs(in, q, y_ref, 0.0);
        status = checked_step(c, in);
        HD_CHECK(status & HD_INVALID_PARAMS, "a step on out-of-range parameters", status);
        ++tampered_steps;
    }
    c->params = saved;
    free(in);
}

/* A controller NAME_init never accepted (zero bytes, a byte pattern or random bytes, then
 * perhaps a refused init): every step, set_params and set_state is refused with
 * NOT_INITIALISED and changes no byte of it; a step outputs q_cmd = q, zero velocities, NaN
 * elsewhere. Then an accepted init makes it step. */
static void uninitialised_controller(const double y_ref[HD_NY]) {
    HD_CTRL *u = malloc(sizeof *u), *copy = malloc(sizeof *copy);
    HD_INPUTS *in = malloc(sizeof *in);
    HD_OUTPUTS *out = malloc(sizeof *out);
    HD_PARAMS p = HD_DEFAULT_PARAMS();
    double q[HD_NQ], chi[HD_NCHI];
    size_t b;
    int k, i, status, fill = hd_int(3);
    for (b = 0; b < sizeof *u; ++b) {
        ((unsigned char *)u)[b] = fill == 0 ? 0u : fill == 1 ? 0xA5u : (unsigned char)hd_next();
    }
    if (hd_chance(0.5)) { /* a refused init leaves it as unusable as before */
        mutate_params(&p);
        if (!params_valid(&p)) {
            HD_CHECK(HD_INIT(u, &p, HD_SPECIAL_Q[0]) == HD_INVALID_PARAMS,
                     "init accepted out-of-range parameters", 0);
        }
        p = HD_DEFAULT_PARAMS();
    }
    memcpy(copy, u, sizeof *u);
    for (k = 0; k < 3; ++k) {
        for (i = 0; i < HD_NQ; ++i) q[i] = HD_SPECIAL_Q[0][i] + 0.1 * hd_normal();
        (void)fill_inputs(in, q, y_ref, 0.2);
        status = HD_STEP(u, in, out);
        ++uninit_steps;
        HD_CHECK(status == HD_NOT_INITIALISED && out->status == status,
                 "a step of an uninitialised controller was not refused", status);
        HD_CHECK(memcmp(out->q_cmd, in->q, sizeof out->q_cmd) == 0,
                 "refused step: q_cmd is not q", status);
        HD_CHECK(hd_all_zero(out->qdot_d, HD_NQ) && hd_all_zero(out->ydot_d, HD_NY),
                 "refused step: velocities not zero", status);
        for (i = 0; i < HD_NCHI; ++i) {
            HD_CHECK(isnan(out->chi_f[i]), "refused step: chi_f not NaN", status);
        }
        HD_CHECK(isnan(out->y[0]) && isnan(out->a_ratio), "refused step: outputs not NaN",
                 status);
        HD_CHECK(memcmp(copy, u, sizeof *u) == 0, "refused step changed the controller", status);
    }
    for (i = 0; i < HD_NCHI; ++i) chi[i] = HD_WARM_START[i];
    HD_CHECK(HD_SET_PARAMS(u, &p) == HD_NOT_INITIALISED, "set_params on an uninitialised", 0);
    HD_CHECK(HD_SET_STATE(u, q, chi) == HD_NOT_INITIALISED, "set_state on an uninitialised", 0);
    HD_CHECK(memcmp(copy, u, sizeof *u) == 0, "refused set_params/state changed it", 0);
    uninit_refusals += 2;
    status = HD_INIT(u, 0, HD_SPECIAL_Q[0]);
    HD_CHECK(!(status & (HD_INVALID_PARAMS | HD_NONFINITE_INPUT)), "init refused", status);
    (void)fill_inputs(in, HD_SPECIAL_Q[0], y_ref, 0.0);
    status = HD_STEP(u, in, out);
    HD_CHECK(!(status & HD_NOT_INITIALISED), "an initialised controller does not step", status);
    free(out);
    free(in);
    free(copy);
    free(u);
}

int main(int argc, char **argv) {
    HD_CTRL *c;
    HD_PARAMS *params;
    long n_steps;
    int b, total = 0;
    if (argc != 3) {
        fprintf(stderr, "usage: %s SEED N_STEPS\n", argv[0]);
        return 2;
    }
    hd_seed((uint64_t)strtoull(argv[1], 0, 10));
    n_steps = strtol(argv[2], 0, 10);
    for (b = 0; b < N_INPUT_FIELDS; ++b) total += HD_INPUT_FIELDS[b].size;
    if (total != N_INPUT_DOUBLES) { /* the inputs struct is read as an array of doubles */
        fprintf(stderr, "inputs: %d doubles in the fields, %d in the struct\n", total,
                N_INPUT_DOUBLES);
        return 2;
    }
    c = malloc(sizeof *c); /* exactly sized: ASan sees any access past the struct */
    params = malloc(sizeof *params);
    (void)checked_init(c, 0, HD_SPECIAL_Q[0]);
    while (steps < n_steps) {
        double q0[HD_NQ], q[HD_NQ], y_ref[HD_NY], target[HD_NQ];
        int len = 1 + hd_int(200), kind = hd_int(20), through = hd_chance(0.5), k, j;
        const double *s = HD_SPECIAL_Q[hd_int(HD_N_SPECIAL)];
        double eps = hd_chance(0.3) ? 0.0 : pow(10.0, hd_range(-12.0, -3.0));
        ++episodes;
        if (hd_chance(0.03)) uninitialised_controller(c->init_out.y);
        /* hostile init first: refused, nothing changed */
        if (hd_chance(0.15)) {
            random_params(params);
            mutate_params(params);
            random_q0(q0);
            (void)checked_init(c, params, q0);
        }
        if (hd_chance(0.1)) {
            random_q0(q0);
            q0[hd_int(HD_NQ)] = hd_chance(0.5) ? NAN : (hd_chance(0.5) ? INFINITY : -INFINITY);
            (void)checked_init(c, 0, q0);
        }
        random_params(params);
        for (j = 0; j < HD_NY; ++j) {
            w_zero += params->w[j] == 0.0;
            w_one += params->w[j] == 1.0;
        }
        random_q0(q0);
        (void)checked_init(c, hd_chance(0.1) ? 0 : params, q0);
        for (j = 0; j < HD_NY; ++j) {
            y_ref[j] = isfinite(c->init_out.y[j]) ? c->init_out.y[j] : 0.0;
        }
        for (j = 0; j < HD_NQ; ++j) {
            q[j] = q0[j];
            target[j] = s[j] + eps * hd_normal();
        }
        for (k = 0; k < len && steps < n_steps; ++k) {
            HD_INPUTS *in = malloc(sizeof *in);
            double q_meas[HD_NQ];
            int status, special = 0;
            hd_step_index = steps;
            if (kind < 13) { /* tracking the command */
                for (j = 0; j < HD_NQ; ++j) q_meas[j] = q[j] + 1e-5 * hd_normal();
                if (hd_chance(0.02)) { /* a jump to a special configuration */
                    for (j = 0; j < HD_NQ; ++j) q_meas[j] = target[j];
                    special = 1;
                }
            } else if (kind < 18) { /* a sweep from q0 to or through a special configuration */
                double t = (through ? 1.3 : 1.5) * (double)k / (double)len;
                if (!through && t > 1.0) t = 1.0; /* then stays there */
                for (j = 0; j < HD_NQ; ++j) q_meas[j] = q0[j] + t * (target[j] - q0[j]);
                special = fabs(t - 1.0) < 0.05;
            } else { /* jumping around */
                for (j = 0; j < HD_NQ; ++j) q_meas[j] = hd_range(-6.5, 6.5);
            }
            if (hd_chance(0.01)) {
                q_meas[hd_int(HD_NQ)] = hd_chance(0.5) ? 1e300 : -DBL_MAX;
                ++huge_steps;
            }
            special_steps += special;
            injected_steps += fill_inputs(in, q_meas, y_ref, kind < 13 ? 0.1 : 0.03);
            status = checked_step(c, in);
            b = kind < 13 ? 0 : kind < 18 ? 1 : 2;
            ++kind_steps[b];
            kind_held[b] += (status & HD_HOLDS) != 0;
            kind_ok[b] += status == HD_OK;
            for (j = 0; j < HD_NQ; ++j) { /* the robot follows, at most 0.02 rad a step */
                double d = c->q_cmd[j] - q[j];
                q[j] += d > 0.02 ? 0.02 : d < -0.02 ? -0.02 : d;
            }
            free(in);
            if (hd_chance(0.003) && steps + 3 <= n_steps) tamper_params(c, q, y_ref); /* 3 steps */
            if (hd_chance(0.02)) try_set_params(c);
            if (hd_chance(0.005)) try_set_state(c);
        }
    }
    hd_step_index = -1;
    printf("steps %ld\nepisodes %ld\nok %ld\nheld %ld\nwarned %ld\n", steps, episodes, steps_ok,
           steps_held, steps_warned);
    for (b = 0; b < N_BITS; ++b) printf("%s %ld\n", STATUS_NAMES[b], bit_count[b]);
    for (b = 0; b < N_BITS; ++b) printf("init_%s %ld\n", STATUS_NAMES[b], init_bits[b]);
    printf("init_calls %ld\ninit_refused_params %ld\ninit_refused_q %ld\n", init_calls,
           init_refused_params, init_refused_q);
    printf("set_params_ok %ld\nset_params_refused %ld\n", set_params_ok, set_params_refused);
    printf("set_params_period %ld\n", set_params_period);
    printf("uninit_steps %ld\nuninit_refusals %ld\n", uninit_steps, uninit_refusals);
    printf("set_state_ok %ld\nset_state_refused %ld\n", set_state_ok, set_state_refused);
    printf("injected_steps %ld\nhuge_steps %ld\nspecial_steps %ld\n", injected_steps, huge_steps,
           special_steps);
    printf("w_zero %ld\nw_one %ld\nextreme_params %ld\n", w_zero, w_one, extreme_params);
    for (b = 0; b < 3; ++b) {
        printf("%s_steps %ld\n%s_held %ld\n%s_ok %ld\n", KIND_NAMES[b], kind_steps[b],
               KIND_NAMES[b], kind_held[b], KIND_NAMES[b], kind_ok[b]);
    }
    printf("taken_fast %ld\ntaken_fast_ok %ld\n", taken_fast, taken_fast_ok);
    printf("implausible_moderate %ld\n", implausible_moderate);
    printf("limits_saturated %ld\nlimits_scaled %ld\nlimits_direction %ld\n", limits_saturated,
           limits_scaled, limits_direction);
    printf("limits_worst_direction %.3g\n", limits_worst_direction);
    printf("tampered_steps %ld\nedge_steps %ld\n", tampered_steps, edge_steps);
    printf("violations %ld\n", hd_violations);
    free(params);
    free(c);
    return hd_violations == 0 ? 0 : 1;
}
