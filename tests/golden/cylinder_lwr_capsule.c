/* ---- part 2: capsule --------------------------------------------------------------------- */
#if !defined(CYLINDER_LWR_PART) || CYLINDER_LWR_PART == 0

static int cylinder_lwr_finite(const cylinder_lwr_num *x, int n) {
    /* x - x is 0 for a finite x and NaN for NaN/Inf, and a sum with a NaN term is NaN: the
     * sum is 0 exactly when every x[i] is finite; no branches */
    cylinder_lwr_num sum = 0;
    int i;
    for (i = 0; i < n; ++i) {
        sum += x[i] - x[i];
    }
    return sum == 0;
}

cylinder_lwr_params cylinder_lwr_default_params(void) {
    cylinder_lwr_params p;
    p.w[0] = 0.8;
    p.w[1] = 0.8;
    p.w[2] = 0;
    p.w[3] = 0;
    p.w[4] = 0;
    p.w[5] = 0;
    p.kp[0] = 5;
    p.kp[1] = 5;
    p.kp[2] = 5;
    p.kp[3] = 5;
    p.kp[4] = 5;
    p.kp[5] = 5;
    p.conflict_weights[0] = 1;
    p.conflict_weights[1] = 1;
    p.conflict_weights[2] = 1;
    p.conflict_weights[3] = 1;
    p.conflict_weights[4] = 1;
    p.conflict_weights[5] = 1;
    p.joint_stiffness[0] = 1000;
    p.joint_stiffness[1] = 1000;
    p.joint_stiffness[2] = 1000;
    p.joint_stiffness[3] = 1000;
    p.joint_stiffness[4] = 1000;
    p.joint_stiffness[5] = 1000;
    p.joint_stiffness[6] = 1000;
    p.joint_weights[0] = 1;
    p.joint_weights[1] = 1;
    p.joint_weights[2] = 1;
    p.joint_weights[3] = 1;
    p.joint_weights[4] = 1;
    p.joint_weights[5] = 1;
    p.joint_weights[6] = 1;
    p.damping = 0.01;
    p.period = 0.001;
    p.compliance_cylinder[0] = 0;
    p.compliance_cylinder[1] = 0;
    p.compliance_cylinder[2] = 0;
    p.compliance_cylinder[3] = 0;
    p.compliance_cylinder[4] = 0;
    p.compliance_cylinder[5] = 0;
    p.compliance_cylinder[6] = 0;
    p.compliance_cylinder[7] = 0;
    p.compliance_cylinder[8] = 0;
    p.compliance_cylinder[9] = 0;
    p.compliance_cylinder[10] = 0;
    p.compliance_cylinder[11] = 0;
    p.compliance_cylinder[12] = 0;
    p.compliance_cylinder[13] = 0;
    p.compliance_cylinder[14] = 0;
    p.compliance_cylinder[15] = 0;
    p.compliance_cylinder[16] = 0;
    p.compliance_cylinder[17] = 0;
    p.compliance_cylinder[18] = 0;
    p.compliance_cylinder[19] = 0;
    p.compliance_cylinder[20] = 0;
    p.compliance_cylinder[21] = 0;
    p.compliance_cylinder[22] = 0;
    p.compliance_cylinder[23] = 0;
    p.compliance_cylinder[24] = 0;
    p.compliance_cylinder[25] = 0;
    p.compliance_cylinder[26] = 0;
    p.compliance_cylinder[27] = 0;
    p.compliance_cylinder[28] = 0;
    p.compliance_cylinder[29] = 0;
    p.compliance_cylinder[30] = 0;
    p.compliance_cylinder[31] = 0;
    p.compliance_cylinder[32] = 0;
    p.compliance_cylinder[33] = 0;
    p.compliance_cylinder[34] = 0;
    p.compliance_cylinder[35] = 0;
    return p;
}

int cylinder_lwr_params_refusal(const cylinder_lwr_params *p, const char **why) {
    int i;
    cylinder_lwr_num x;
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        x = p->w[i];
        if (!(x >= 0 && x <= 1)) {
            if (why != 0) {
                *why = "w must lie in [0, 1]";
            }
            return 0 + i;
        }
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        x = p->conflict_weights[i];
        if (!(x >= 1e-06 && x <= 1000000)) {
            if (why != 0) {
                *why = "conflict_weights must lie in [1e-06, 1000000]";
            }
            return 12 + i;
        }
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        x = p->joint_stiffness[i];
        if (!(x >= 0.001 && x <= 100000000)) {
            if (why != 0) {
                *why = "joint_stiffness must lie in [0.001, 100000000]";
            }
            return 18 + i;
        }
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        x = p->joint_weights[i];
        if (!(x >= 1e-06 && x <= 1000000)) {
            if (why != 0) {
                *why = "joint_weights must lie in [1e-06, 1000000]";
            }
            return 25 + i;
        }
    }
    for (i = 0; i < 1; ++i) {
        x = p->damping;
        if (!(x >= 0 && x <= 10)) {
            if (why != 0) {
                *why = "damping must lie in [0, 10]";
            }
            return 32 + i;
        }
    }
    for (i = 0; i < 1; ++i) {
        x = p->period;
        if (!(x >= 1e-06 && x <= 1)) {
            if (why != 0) {
                *why = "period must lie in [1e-06, 1]";
            }
            return 33 + i;
        }
    }
    for (i = 0; i < 36; ++i) {
        x = p->compliance_cylinder[i];
        if (!((i % 6 == i / 6 ? x >= 0 : x >= -1) && x <= 1)) {
            if (why != 0) {
                *why = "compliance_cylinder must lie in [0, 1] on the diagonal and in [-1, 1] off it";
            }
            return 34 + i;
        }
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        x = p->kp[i];
        if (!(x >= 0 && x * p->period <= 1)) {
            if (why != 0) {
                *why = "kp must be >= 0 with kp * period <= 1";
            }
            return 6 + i;
        }
    }
    (void)i;
    (void)x;
    if (why != 0) {
        *why = 0;
    }
    return -1;
}

static int cylinder_lwr_check_params(const cylinder_lwr_params *p) {
    return cylinder_lwr_params_refusal(p, 0) < 0 ? CYLINDER_LWR_OK : CYLINDER_LWR_INVALID_PARAMS;
}

int cylinder_lwr_set_params(cylinder_lwr_controller *c, const cylinder_lwr_params *params) {
    if (c->ready != CYLINDER_LWR_READY) {
        return CYLINDER_LWR_NOT_INITIALISED;
    }
    if (cylinder_lwr_check_params(params) != CYLINDER_LWR_OK || params->period != c->params.period) {
        return CYLINDER_LWR_INVALID_PARAMS; /* out of range, or not the period cylinder_lwr_init fixed */
    }
    c->params = *params;
    return CYLINDER_LWR_OK;
}

int cylinder_lwr_set_state(cylinder_lwr_controller *c, const cylinder_lwr_num q_cmd[CYLINDER_LWR_NQ], const cylinder_lwr_num chi_f[CYLINDER_LWR_NCHI]) {
    int i;
    if (c->ready != CYLINDER_LWR_READY) {
        return CYLINDER_LWR_NOT_INITIALISED;
    }
    if (!cylinder_lwr_finite(q_cmd, CYLINDER_LWR_NQ) || !cylinder_lwr_finite(chi_f, CYLINDER_LWR_NCHI)) {
        return CYLINDER_LWR_NONFINITE_INPUT;
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        c->q_cmd[i] = q_cmd[i];
    }
    for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
        c->chi_f[i] = chi_f[i];
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        c->qdot_d[i] = 0; /* a command set from outside starts from rest */
    }
    return CYLINDER_LWR_OK;
}

void cylinder_lwr_get_state(const cylinder_lwr_controller *c, cylinder_lwr_num q_cmd[CYLINDER_LWR_NQ], cylinder_lwr_num chi_f[CYLINDER_LWR_NCHI]) {
    int i;
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        q_cmd[i] = c->q_cmd[i];
    }
    for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
        chi_f[i] = c->chi_f[i];
    }
}

static void cylinder_lwr_bind(cylinder_lwr_controller *c, const cylinder_lwr_inputs *in, cylinder_lwr_outputs *out) {
    c->arg[0] = in->q;
    c->arg[1] = c->q_cmd;
    c->arg[2] = in->tau_ext;
    c->arg[3] = c->chi_f;
    c->arg[4] = c->qdot_d;
    c->arg[5] = in->y_d;
    c->arg[6] = in->y_d_dot;
    c->arg[7] = in->tau_y_d;
    c->arg[8] = in->tau_y_d_dot;
    c->arg[9] = c->params.w;
    c->arg[10] = c->params.kp;
    c->arg[11] = c->params.conflict_weights;
    c->arg[12] = c->params.joint_stiffness;
    c->arg[13] = c->params.joint_weights;
    c->arg[14] = &c->params.damping;
    c->arg[15] = &c->params.period;
    c->arg[16] = c->params.compliance_cylinder;
    c->res[0] = out->qdot_d;
    c->res[1] = out->q_cmd;
    c->res[2] = out->chi_f;
    c->res[3] = out->closure_residual;
    c->res[4] = out->y;
    c->res[5] = out->ydot_d;
    c->res[6] = out->tau_y;
    c->res[7] = out->C_y;
    c->res[8] = out->J_vkc;
    c->res[9] = out->A;
    c->res[10] = out->jf_ratio;
    c->res[11] = &out->a_ratio;
    c->res[12] = &out->task_scale;
    c->res[13] = out->saturation;
    c->res[14] = out->ydot_cut;
}

/* status bits of a kernel result in out */
static int cylinder_lwr_check(const cylinder_lwr_outputs *out) {
    int status = CYLINDER_LWR_OK;
    int t;
    for (t = 0; t < CYLINDER_LWR_NT; ++t) {
        if (!(out->closure_residual[t] <= CYLINDER_LWR_CLOSURE_TOL)) {
            status |= CYLINDER_LWR_CLOSURE_NOT_CONVERGED;
        }
        if (!(out->jf_ratio[t] >= CYLINDER_LWR_JF_RATIO_TOL)) {
            status |= CYLINDER_LWR_SINGULAR_JF;
        }
    }
    if (!(out->a_ratio >= CYLINDER_LWR_A_RATIO_TOL)) {
        status |= CYLINDER_LWR_SINGULAR_A;
    }
    if (!(cylinder_lwr_finite(out->q_cmd, CYLINDER_LWR_NQ) & cylinder_lwr_finite(out->qdot_d, CYLINDER_LWR_NQ) &
          cylinder_lwr_finite(out->ydot_d, CYLINDER_LWR_NY) & cylinder_lwr_finite(out->chi_f, CYLINDER_LWR_NCHI))) {
        status |= CYLINDER_LWR_NONFINITE_RESULT;
    }
    return status;
}

/* a held step: q_cmd and chi_f from the (unchanged) state, zero velocities */
static void cylinder_lwr_hold(const cylinder_lwr_controller *c, cylinder_lwr_outputs *out) {
    int i;
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        out->q_cmd[i] = c->q_cmd[i];
        out->qdot_d[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        out->ydot_d[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
        out->chi_f[i] = c->chi_f[i];
    }
}

int cylinder_lwr_close_loop(cylinder_lwr_controller *c, const cylinder_lwr_num q[CYLINDER_LWR_NQ], cylinder_lwr_num chi_f[CYLINDER_LWR_NCHI]) {
    /* as itasc_spec.model.startup.search: every arithmetic operation is in the kernel */
    static const cylinder_lwr_num ws[CYLINDER_LWR_NCHI] = CYLINDER_LWR_WARM_START;
    cylinder_lwr_num best[CYLINDER_LWR_NT];
    const cylinder_lwr_num *arg[4];
    cylinder_lwr_num *res[3];
    int s, k, i, t, closed = 1;
    arg[0] = q;
    arg[1] = c->su_chi;
    arg[2] = ws;
    arg[3] = &c->su_seed;
    res[0] = c->su_next;
    res[1] = c->su_residual;
    res[2] = c->su_distance;
    for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
        chi_f[i] = ws[i];
    }
    for (t = 0; t < CYLINDER_LWR_NT; ++t) {
        best[t] = HUGE_VAL;
    }
    for (s = 0; s < CYLINDER_LWR_STARTUP_SEEDS; ++s) {
        for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
            c->su_chi[i] = ws[i];
        }
        c->su_seed = (cylinder_lwr_num)s;
        for (k = 0; k < CYLINDER_LWR_STARTUP_ITERATIONS; ++k) {
            int all = 1;
            (void)cylinder_lwr_startup_kernel(arg, res, c->iw, c->w);
            for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
                c->su_chi[i] = c->su_next[i];
            }
            c->su_seed = -1;
            for (t = 0; t < CYLINDER_LWR_NT; ++t) {
                all = all && c->su_residual[t] <= CYLINDER_LWR_STARTUP_TOL;
            }
            if (all) {
                break;
            }
        }
        for (t = 0; t < CYLINDER_LWR_NT; ++t) {
            if (c->su_residual[t] <= CYLINDER_LWR_STARTUP_TOL && c->su_distance[t] < best[t]) {
                best[t] = c->su_distance[t];
                for (i = 6 * t; i < 6 * t + 6; ++i) {
                    chi_f[i] = c->su_chi[i];
                }
            }
        }
    }
    for (t = 0; t < CYLINDER_LWR_NT; ++t) {
        closed = closed && best[t] < HUGE_VAL;
    }
    return closed ? CYLINDER_LWR_OK : CYLINDER_LWR_CLOSURE_NOT_CONVERGED;
}

/* 1 if some |x[i]| is above bound[i] (NaN is not) */
static int cylinder_lwr_beyond(const cylinder_lwr_num *x, const cylinder_lwr_num *bound, int n) {
    int i, out = 0;
    for (i = 0; i < n; ++i) {
        out |= fabs(x[i]) > bound[i];
    }
    return out;
}

/* 1 if some x[i] is below lo[i] or above hi[i] (NaN is not) */
static int cylinder_lwr_outside(const cylinder_lwr_num *x, const cylinder_lwr_num *lo, const cylinder_lwr_num *hi, int n) {
    int i, out = 0;
    for (i = 0; i < n; ++i) {
        out |= x[i] < lo[i] || x[i] > hi[i];
    }
    return out;
}

/* 1 if every parameter is in its range: NAME_params_refusal's conditions, without its early
 * returns and texts (it runs at every step) */
static int cylinder_lwr_params_ok(const cylinder_lwr_params *p) {
    int i, j, ok = 1;
    cylinder_lwr_num x;
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        x = p->w[i];
        ok &= x >= 0 && x <= 1;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        x = p->kp[i];
        ok &= x >= 0 && x * p->period <= 1;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        x = p->conflict_weights[i];
        ok &= x >= 1e-06 && x <= 1000000;
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        x = p->joint_stiffness[i];
        ok &= x >= 0.001 && x <= 100000000;
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        x = p->joint_weights[i];
        ok &= x >= 1e-06 && x <= 1000000;
    }
    i = 0;
    x = p->damping;
    ok &= x >= 0 && x <= 10;
    i = 0;
    x = p->period;
    ok &= x >= 1e-06 && x <= 1;
    for (j = 0; j < 6; ++j) { /* a 6x6, column-major: its diagonal has its own lower end */
        for (i = 0; i < 6; ++i) {
            x = p->compliance_cylinder[i + 6 * j];
            ok &= (i == j ? x >= 0 : x >= -1) && x <= 1;
        }
    }
    (void)i;
    (void)j;
    return ok;
}

/* status bits of finite inputs that cannot be trusted: outside their plausible ranges, or
 * parameters out of range (checked before the kernel runs) */
static int cylinder_lwr_implausible_inputs(const cylinder_lwr_controller *c, const cylinder_lwr_inputs *in) {
    int status = CYLINDER_LWR_OK;
    {
        static const cylinder_lwr_num lo[CYLINDER_LWR_NQ] = CYLINDER_LWR_Q_PLAUSIBLE_MIN;
        static const cylinder_lwr_num hi[CYLINDER_LWR_NQ] = CYLINDER_LWR_Q_PLAUSIBLE_MAX;
        if (cylinder_lwr_outside(in->q, lo, hi, CYLINDER_LWR_NQ)) {
            status |= CYLINDER_LWR_IMPLAUSIBLE_MEASUREMENT;
        }
    }
    {
        static const cylinder_lwr_num lo[CYLINDER_LWR_NQ] = CYLINDER_LWR_TAU_EXT_PLAUSIBLE_MIN;
        static const cylinder_lwr_num hi[CYLINDER_LWR_NQ] = CYLINDER_LWR_TAU_EXT_PLAUSIBLE_MAX;
        if (cylinder_lwr_outside(in->tau_ext, lo, hi, CYLINDER_LWR_NQ)) {
            status |= CYLINDER_LWR_IMPLAUSIBLE_MEASUREMENT;
        }
    }
    {
        static const cylinder_lwr_num lo[CYLINDER_LWR_NY] = CYLINDER_LWR_Y_D_PLAUSIBLE_MIN;
        static const cylinder_lwr_num hi[CYLINDER_LWR_NY] = CYLINDER_LWR_Y_D_PLAUSIBLE_MAX;
        if (cylinder_lwr_outside(in->y_d, lo, hi, CYLINDER_LWR_NY)) {
            status |= CYLINDER_LWR_IMPLAUSIBLE_SETPOINT;
        }
    }
    if (!cylinder_lwr_params_ok(&c->params)) {
        status |= CYLINDER_LWR_INVALID_PARAMS;
    }
    return status;
}

/* status bits of set-points that demand more of the joints than is plausible, through the
 * kernel's A (NY x NQ) and C_y, column-major: sums in the order of the model's rules */
static int cylinder_lwr_demands(const cylinder_lwr_inputs *in, const cylinder_lwr_outputs *out) {
    static const cylinder_lwr_num qdot_implausible[CYLINDER_LWR_NQ] = CYLINDER_LWR_QDOT_IMPLAUSIBLE;
    static const cylinder_lwr_num tau_max[CYLINDER_LWR_NQ] = CYLINDER_LWR_TAU_EXT_PLAUSIBLE_MAX;
    cylinder_lwr_num reach[CYLINDER_LWR_NY]; /* the largest |ydot_i| the joints give at QDOT_IMPLAUSIBLE */
    cylinder_lwr_num rate[CYLINDER_LWR_NY];
    cylinder_lwr_num acc;
    int i, j, status = CYLINDER_LWR_OK;
    /* each sum in ascending order of its index, as the model's rules: column by column */
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        reach[i] = fabs(out->A[i]) * qdot_implausible[0];
    }
    for (j = 1; j < CYLINDER_LWR_NQ; ++j) {
        for (i = 0; i < CYLINDER_LWR_NY; ++i) {
            reach[i] = reach[i] + fabs(out->A[i + CYLINDER_LWR_NY * j]) * qdot_implausible[j];
        }
    }
    for (j = 0; j < CYLINDER_LWR_NQ; ++j) { /* the joint torques A^T tau_y_d */
        acc = out->A[CYLINDER_LWR_NY * j] * in->tau_y_d[0];
        for (i = 1; i < CYLINDER_LWR_NY; ++i) {
            acc = acc + out->A[i + CYLINDER_LWR_NY * j] * in->tau_y_d[i];
        }
        if (fabs(acc) > tau_max[j]) {
            status |= CYLINDER_LWR_IMPLAUSIBLE_SETPOINT;
        }
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        if (fabs(in->y_d_dot[i]) > reach[i]) {
            status |= CYLINDER_LWR_IMPLAUSIBLE_RATE;
        }
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) { /* the output rates C_y tau_y_d_dot */
        rate[i] = out->C_y[i] * in->tau_y_d_dot[0];
    }
    for (j = 1; j < CYLINDER_LWR_NY; ++j) {
        for (i = 0; i < CYLINDER_LWR_NY; ++i) {
            rate[i] = rate[i] + out->C_y[i + CYLINDER_LWR_NY * j] * in->tau_y_d_dot[j];
        }
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        if (fabs(rate[i]) > reach[i]) {
            status |= CYLINDER_LWR_IMPLAUSIBLE_RATE;
        }
    }
    (void)rate;
    (void)acc;
    return status;
}

/* the outputs a held or refused step does not compute: NaN */
static void cylinder_lwr_not_computed(cylinder_lwr_outputs *out) {
    int i;
    for (i = 0; i < CYLINDER_LWR_NT; ++i) {
        out->closure_residual[i] = (cylinder_lwr_num)NAN;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        out->y[i] = (cylinder_lwr_num)NAN;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        out->tau_y[i] = (cylinder_lwr_num)NAN;
    }
    for (i = 0; i < CYLINDER_LWR_NY * CYLINDER_LWR_NY; ++i) {
        out->C_y[i] = (cylinder_lwr_num)NAN;
    }
    for (i = 0; i < CYLINDER_LWR_NCHI * 6; ++i) {
        out->J_vkc[i] = (cylinder_lwr_num)NAN;
    }
    for (i = 0; i < CYLINDER_LWR_NY * CYLINDER_LWR_NQ; ++i) {
        out->A[i] = (cylinder_lwr_num)NAN;
    }
    for (i = 0; i < CYLINDER_LWR_NT; ++i) {
        out->jf_ratio[i] = (cylinder_lwr_num)NAN;
    }
    out->a_ratio = (cylinder_lwr_num)NAN;
    out->task_scale = (cylinder_lwr_num)NAN;
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        out->saturation[i] = (cylinder_lwr_num)NAN;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        out->ydot_cut[i] = (cylinder_lwr_num)NAN;
    }
    (void)i;
}

/* a step of a controller cylinder_lwr_init has not accepted: no state to hold, so q_cmd = q (stand
 * still where the robot is), zero velocities, everything else NaN */
static void cylinder_lwr_refuse(const cylinder_lwr_inputs *in, cylinder_lwr_outputs *out) {
    int i;
    cylinder_lwr_not_computed(out);
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        out->q_cmd[i] = in->q[i];
        out->qdot_d[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        out->ydot_d[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
        out->chi_f[i] = (cylinder_lwr_num)NAN;
    }
    out->status = CYLINDER_LWR_NOT_INITIALISED;
}

int cylinder_lwr_init(cylinder_lwr_controller *c, const cylinder_lwr_params *params, const cylinder_lwr_num q0[CYLINDER_LWR_NQ]) {
    int i, status;
    if (params != 0 && cylinder_lwr_check_params(params) != CYLINDER_LWR_OK) {
        return CYLINDER_LWR_INVALID_PARAMS;
    }
    if (!cylinder_lwr_finite(q0, CYLINDER_LWR_NQ)) {
        return CYLINDER_LWR_NONFINITE_INPUT;
    }
    c->params = params != 0 ? *params : cylinder_lwr_default_params();
    if (cylinder_lwr_check_params(&c->params) != CYLINDER_LWR_OK) {
        return CYLINDER_LWR_INVALID_PARAMS;
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        c->q_cmd[i] = q0[i];
        c->qdot_d[i] = 0;
    }
    status = cylinder_lwr_close_loop(c, q0, c->chi_f);
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        c->init_in.q[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        c->init_in.tau_ext[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        c->init_in.y_d[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        c->init_in.y_d_dot[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        c->init_in.tau_y_d[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        c->init_in.tau_y_d_dot[i] = 0;
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        c->init_in.q[i] = q0[i];
    }
    /* one step evaluated at the closed loop, for its status (singularities) */
    cylinder_lwr_bind(c, &c->init_in, &c->init_out);
    (void)cylinder_lwr_kernel(c->arg, c->res, c->iw, c->w);
    status |= cylinder_lwr_check(&c->init_out);
    if (status & (CYLINDER_LWR_CLOSURE_NOT_CONVERGED | CYLINDER_LWR_NONFINITE_RESULT)) {
        static const cylinder_lwr_num ws[CYLINDER_LWR_NCHI] = CYLINDER_LWR_WARM_START;
        for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
            c->chi_f[i] = ws[i];
        }
    }
    c->init_out.status = status;
    c->ready = CYLINDER_LWR_READY; /* parameters and q0 accepted: steps may run */
    return status;
}

int cylinder_lwr_step(cylinder_lwr_controller *c, const cylinder_lwr_inputs *in, cylinder_lwr_outputs *out) {
    int i, status;
    static const cylinder_lwr_num qdot_implausible[CYLINDER_LWR_NQ] = CYLINDER_LWR_QDOT_IMPLAUSIBLE;
    if (c->ready != CYLINDER_LWR_READY) {
        cylinder_lwr_refuse(in, out);
        return out->status;
    }
    if (!(cylinder_lwr_finite(in->q, CYLINDER_LWR_NQ) &
          cylinder_lwr_finite(in->tau_ext, CYLINDER_LWR_NQ) &
          cylinder_lwr_finite(in->y_d, CYLINDER_LWR_NY) &
          cylinder_lwr_finite(in->y_d_dot, CYLINDER_LWR_NY) &
          cylinder_lwr_finite(in->tau_y_d, CYLINDER_LWR_NY) &
          cylinder_lwr_finite(in->tau_y_d_dot, CYLINDER_LWR_NY))) {
        cylinder_lwr_hold(c, out);
        cylinder_lwr_not_computed(out);
        for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
            c->qdot_d[i] = 0; /* the held command stands still */
        }
        out->status = CYLINDER_LWR_NONFINITE_INPUT;
        return out->status;
    }
    status = cylinder_lwr_implausible_inputs(c, in);
    if (status != CYLINDER_LWR_OK) { /* finite but not to be trusted: nothing computed */
        cylinder_lwr_hold(c, out);
        cylinder_lwr_not_computed(out);
        out->status = status;
        return status;
    }
    cylinder_lwr_bind(c, in, out);
    (void)cylinder_lwr_kernel(c->arg, c->res, c->iw, c->w);
    status = cylinder_lwr_check(out);
    if (cylinder_lwr_beyond(out->qdot_d, qdot_implausible, CYLINDER_LWR_NQ)) {
        status |= CYLINDER_LWR_IMPLAUSIBLE_RESULT; /* beyond what any limit allows: not taken */
    }
    if (cylinder_lwr_finite(out->A, CYLINDER_LWR_NY * CYLINDER_LWR_NQ)) {
        status |= cylinder_lwr_demands(in, out); /* through a finite A only: else NONFINITE_RESULT */
    }
    if (status & CYLINDER_LWR_HOLDS) {
        cylinder_lwr_hold(c, out);
    } else {
        static const cylinder_lwr_num qdot_max[CYLINDER_LWR_NQ] = CYLINDER_LWR_QDOT_MAX;
        static const cylinder_lwr_num q_min[CYLINDER_LWR_NQ] = CYLINDER_LWR_Q_MIN;
        static const cylinder_lwr_num q_max[CYLINDER_LWR_NQ] = CYLINDER_LWR_Q_MAX;
        for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
            c->q_cmd[i] = out->q_cmd[i];
            if (fabs(out->qdot_d[i]) > qdot_max[i]) {
                status |= CYLINDER_LWR_VELOCITY_LIMIT;
            }
            if (out->q_cmd[i] < q_min[i] || out->q_cmd[i] > q_max[i]) {
                status |= CYLINDER_LWR_JOINT_LIMIT;
            }
            if (out->saturation[i] != 0) {
                status |= CYLINDER_LWR_SATURATED;
            }
        }
        if (out->task_scale != 1) {
            status |= CYLINDER_LWR_TASK_SCALED;
        }
        for (i = 0; i < CYLINDER_LWR_NCHI; ++i) {
            c->chi_f[i] = out->chi_f[i];
        }
        for (i = 0; i < CYLINDER_LWR_NY; ++i) {
            if (out->ydot_cut[i] != 0) {
                status |= CYLINDER_LWR_CONTACT_LOST;
            }
        }
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        c->qdot_d[i] = out->qdot_d[i]; /* taken: the command's velocity; held: 0 */
    }
    out->status = status;
    return status;
}

int cylinder_lwr_eval(cylinder_lwr_controller *c, const cylinder_lwr_num *const *arg, cylinder_lwr_num *const *res) {
    c->res[0] = res[0];
    c->res[1] = res[1];
    c->res[2] = res[2];
    c->res[3] = res[3];
    c->res[4] = res[4];
    c->res[5] = res[5];
    c->res[6] = res[6];
    c->res[7] = res[7];
    c->res[8] = res[8];
    c->res[9] = res[9];
    c->res[10] = res[10];
    c->res[11] = res[11];
    c->res[12] = res[12];
    c->res[13] = res[13];
    c->res[14] = res[14];
    return cylinder_lwr_kernel(arg, c->res, c->iw, c->w);
}

void cylinder_lwr_sizes(int sizes[4]) {
    sizes[0] = (int)sizeof(cylinder_lwr_inputs);
    sizes[1] = (int)sizeof(cylinder_lwr_params);
    sizes[2] = (int)sizeof(cylinder_lwr_outputs);
    sizes[3] = (int)sizeof(cylinder_lwr_controller);
}

const char *cylinder_lwr_spec_sha256(void) {
    return CYLINDER_LWR_SPEC_SHA256;
}
#endif
