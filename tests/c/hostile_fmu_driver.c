/* hostile_fmu_driver.c: an FMU's fmi2 functions (dlopen'ed from binaries/linux64/NAME.so)
 * under hostile inputs; tests/backends/test_hostile_inputs.py builds the FMU binary and this driver
 * with ASan + UBSan, and plain for valgrind.
 *
 * usage: hostile_fmu_driver SEED N_STEPS PATH/TO/NAME.so
 *
 * hostile_fmu_layout.h (written by the test from the FMU's manifest) holds the GUID, the Real
 * blocks (base value reference, size, causality, the range a parameter must lie in), the status
 * value reference and bits, and the special joint configurations (as for hostile_driver.c).
 *
 * Episodes as in hostile_driver.c, through the FMI 2.0 calling sequence: fmi2Instantiate (or
 * fmi2Reset), fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2SetReal of random valid
 * parameters (w exactly 0 or 1 or random, extreme in-range values) and of out-of-range ones
 * (refused, nothing changed), fmi2SetReal of q, fmi2ExitInitializationMode (refused for a
 * non-finite q), then per step fmi2SetReal of the inputs (NaN/Inf/huge/denormal elements
 * injected), fmi2DoStep of one controller period (sometimes 2..5), fmi2GetInteger of the status
 * and fmi2GetReal of everything. In between: refused communication step sizes (more than
 * HF_MAX_STEPS periods too) and communication points (NaN, Inf, backwards, ahead), refused values
 * (out of range, fixed parameters in step mode, outputs, unknown value references), tunable
 * changes, FMU state save/restore (the same steps replayed give the same bits), fmi2Terminate.
 *
 * Checked after every fmi2DoStep of one period: NONFINITE_INPUT exactly when an input is not
 * finite (then alone); with none of the HOLDS bits every Real output is finite; with one, q_cmd
 * is the previous q_cmd bit for bit, qdot_d and ydot_d are zero, chi_f is the previous one. A
 * refused call returns fmi2Error and changes no value. Every allocation is freed.
 */
#include <dlfcn.h>
#include <stdarg.h>

#include "fmi2FunctionTypes.h"
#include "hostile_common.h"

#define HF_INPUT 0
#define HF_OUTPUT 1
#define HF_TUNABLE 2
#define HF_FIXED 3

typedef struct {
    const char *name;
    unsigned base;
    int size;
    int rows;
    int kind;
    hd_interval range;
} hf_block;

#include "hostile_fmu_layout.h"

#define N_BLOCKS ((int)(sizeof HF_BLOCKS / sizeof HF_BLOCKS[0]))

/* ---- the fmi2 functions ------------------------------------------------------------------------ */
static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealStatusTYPE *get_real_status;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} fmi;

static void *symbol(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (p == NULL) {
        fprintf(stderr, "dlsym %s: %s\n", name, dlerror());
        exit(3);
    }
    return p;
}

/* ---- callbacks: a formatting logger, counted allocations ---------------------------------------- */
static long log_count[6], allocations = 0, frees = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    char text[1024];
    va_list ap;
    (void)env;
    (void)instance;
    (void)category;
    va_start(ap, message);
    (void)vsnprintf(text, sizeof text, message, ap); /* messages are format strings */
    va_end(ap);
    if ((int)status >= 0 && (int)status < 6) ++log_count[status];
    if (getenv("HF_SHOW_LOG") != NULL) fprintf(stderr, "log %d: %s\n", (int)status, text);
}

static void *allocate(size_t n, size_t size) {
    ++allocations;
    return calloc(n, size);
}

static void release(void *p) {
    if (p != NULL) ++frees;
    free(p);
}

/* ---- value references ------------------------------------------------------------------------- */
static fmi2ValueReference all_vr[HF_N_REAL], input_vr[HF_N_REAL], param_vr[HF_N_REAL];
static fmi2ValueReference tunable_vr[HF_N_REAL], output_vr[HF_N_REAL];
static int n_input = 0, n_param = 0, n_tunable = 0, n_output = 0;
static int vr_block[HF_N_REAL], vr_index[HF_N_REAL]; /* block and element of each reference */

static void index_references(void) {
    int b, k;
    for (k = 0; k < HF_N_REAL; ++k) all_vr[k] = (fmi2ValueReference)k;
    for (b = 0; b < N_BLOCKS; ++b) {
        const hf_block *f = &HF_BLOCKS[b];
        for (k = 0; k < f->size; ++k) {
            unsigned vr = f->base + (unsigned)k;
            vr_block[vr] = b;
            vr_index[vr] = k;
            if (f->kind == HF_INPUT) input_vr[n_input++] = vr;
            if (f->kind == HF_TUNABLE || f->kind == HF_FIXED) param_vr[n_param++] = vr;
            if (f->kind == HF_TUNABLE) tunable_vr[n_tunable++] = vr;
            if (f->kind == HF_OUTPUT) output_vr[n_output++] = vr;
        }
    }
}

static double *block_of(double *vals, int b) { return vals + HF_BLOCKS[b].base; }

/* the period in a values array */
static double period_of(const double *x) { return x[HF_BLOCKS[HF_B_PERIOD].base]; }

/* would the FMU accept value x for reference vr (a parameter), with this period? */
static int element_valid(unsigned vr, double x, double period) {
    return value_valid(x, &HF_BLOCKS[vr_block[vr]].range, vr_index[vr], period);
}

/* would it accept every parameter of the values array x? */
static int all_params_valid(const double *x) {
    int i;
    for (i = 0; i < n_param; ++i) {
        if (!element_valid(param_vr[i], x[param_vr[i]], period_of(x))) return 0;
    }
    return 1;
}

/* ---- tallies ----------------------------------------------------------------------------------- */
/* STATUS_BITS, STATUS_NAMES, N_BITS: in the layout header, from the manifest */
static long steps = 0, steps_ok = 0, steps_held = 0, steps_warned = 0, bit_count[N_BITS];
static long multi_steps = 0, episodes = 0, instantiations = 0, resets = 0, terminations = 0;
static long init_warning = 0, init_refused_q = 0, set_params_ok = 0, set_params_refused = 0;
static long refused_step_sizes = 0, refused_other = 0, tunable_changes = 0, state_replays = 0;
static long refused_times = 0;
static long injected_steps = 0, special_steps = 0, w_zero = 0, w_one = 0, extreme_params = 0;

/* ---- helpers ----------------------------------------------------------------------------------- */
static fmi2Component inst = NULL;
static double vals[HF_N_REAL], prev[HF_N_REAL];

static void get_all(double *out) {
    fmi2Status st = fmi.get_real(inst, all_vr, HF_N_REAL, out);
    HD_CHECK(st == fmi2OK, "fmi2GetReal of all variables failed", (int)st);
}

static int get_status(void) {
    fmi2ValueReference vr = HF_STATUS_VR;
    fmi2Integer status = -1;
    fmi2Status st = fmi.get_integer(inst, &vr, 1, &status);
    HD_CHECK(st == fmi2OK, "fmi2GetInteger of the status failed", (int)st);
    return (int)status;
}

/* fmi2SetReal of n parameter values: accepted exactly when all parameters as they would be
 * are in range (kp against the period); refused ones change nothing */
static void set_params(const fmi2ValueReference *vr, const double *x, int n) {
    double before[HF_N_REAL], after[HF_N_REAL], candidate[HF_N_REAL];
    int i, valid;
    fmi2Status st;
    get_all(before);
    memcpy(candidate, before, sizeof candidate); /* the parameters as they would be */
    for (i = 0; i < n; ++i) candidate[vr[i]] = x[i];
    valid = all_params_valid(candidate);
    st = fmi.set_real(inst, vr, (size_t)n, x);
    get_all(after);
    if (valid) {
        ++set_params_ok;
        HD_CHECK(st == fmi2OK, "fmi2SetReal refused in-range parameters", (int)st);
        for (i = 0; i < n; ++i) { /* the last value given for a reference is the one set */
            int j, last = 1;
            for (j = i + 1; j < n; ++j) last = last && vr[j] != vr[i];
            HD_CHECK(!last || memcmp(&after[vr[i]], &x[i], sizeof x[i]) == 0,
                     "fmi2SetReal: parameter not set", (int)st);
        }
    } else {
        ++set_params_refused;
        HD_CHECK(st == fmi2Error, "fmi2SetReal accepted out-of-range parameters", (int)st);
        HD_CHECK(memcmp(before, after, sizeof before) == 0, "refused fmi2SetReal changed values",
                 (int)st);
    }
}

/* random parameters around the start values, in range for the FMU (sometimes one extreme);
 * x holds the n_param values in the order of param_vr. kp is drawn after the period. */
static void random_params(const double *start, double *x) {
    int i, j, pass;
    double all[HF_N_REAL];
    for (i = 0; i < n_param; ++i) x[i] = start[param_vr[i]];
    if (hd_chance(0.3)) return;
    for (pass = 0; pass < 2; ++pass) {
        for (i = 0; i < N_BLOCKS; ++i) {
            const hf_block *f = &HF_BLOCKS[i];
            int first;
            double period;
            if (f->kind != HF_TUNABLE && f->kind != HF_FIXED) continue;
            if (((f->range.flags & HD_R_PER_PERIOD) != 0) != (pass == 1)) continue;
            for (first = 0; param_vr[first] != f->base; ++first) {
            }
            if (f->range.flags & HD_R_COMPLIANCE) {
                int kind = hd_int(10);
                if (kind < 5) continue;
                for (j = 0; j < f->size; ++j) x[first + j] = 0.0;
                for (j = 0; j < f->rows; ++j) {
                    x[first + j * (f->rows + 1)] = pow(10, hd_range(-6, -2));
                }
                if (kind == 9) { /* not symmetric, indefinite, diagonal >= 0 */
                    for (j = 0; j < f->size; ++j) {
                        double v = hd_range(-1.0, 1.0) * pow(10.0, hd_range(-6, 0));
                        x[first + j] = j % f->rows == j / f->rows ? fabs(v) : v;
                    }
                }
                continue;
            }
            if (f->range.hi != 1.0 && hd_chance(0.5)) continue;
            for (j = 0; j < n_param; ++j) all[param_vr[j]] = x[j];
            period = period_of(all);
            for (j = 0; j < f->size; ++j) {
                x[first + j] = valid_value(x[first + j], &f->range, j, period);
            }
        }
    }
    if (hd_chance(0.15)) {
        i = hd_int(n_param);
        for (j = 0; j < n_param; ++j) all[param_vr[j]] = x[j];
        x[i] = extreme_value(&HF_BLOCKS[vr_block[param_vr[i]]].range, vr_index[param_vr[i]],
                             period_of(all));
        ++extreme_params;
    }
}

static void mutate_params(double *x) {
    int k, n = 1 + hd_int(3);
    for (k = 0; k < n; ++k) {
        int i = hd_int(n_param);
        unsigned vr = param_vr[i];
        x[i] = hd_chance(0.8) ? invalid_value(&HF_BLOCKS[vr_block[vr]].range, vr_index[vr], 1e-3)
                              : hd_hostile();
    }
}

static void random_q0(double q0[HD_NQ]) {
    int i, kind = hd_int(20);
    const double *nominal = HD_SPECIAL_Q[0];
    if (kind < 11) {
        for (i = 0; i < HD_NQ; ++i) q0[i] = nominal[i] + 0.1 * hd_normal();
    } else if (kind < 16) {
        const double *s = HD_SPECIAL_Q[hd_int(HD_N_SPECIAL)];
        double eps = hd_chance(0.3) ? 0.0 : pow(10.0, hd_range(-12.0, -2.0));
        for (i = 0; i < HD_NQ; ++i) q0[i] = s[i] + eps * hd_normal();
    } else if (kind < 19) {
        for (i = 0; i < HD_NQ; ++i) q0[i] = hd_range(-6.5, 6.5);
    } else {
        for (i = 0; i < HD_NQ; ++i) q0[i] = nominal[i];
        q0[hd_int(HD_NQ)] = hd_chance(0.5) ? 1e300 : -1e150;
    }
}

static void fill_inputs(double *x, const double q[HD_NQ], const double y_ref[HD_NY]) {
    int i;
    for (i = 0; i < HD_NQ; ++i) {
        block_of(x, HF_B_Q)[i] = q[i];
        block_of(x, HF_B_TAU_EXT)[i] = hd_range(-5.0, 5.0);
    }
    for (i = 0; i < HD_NY; ++i) {
        block_of(x, HF_B_Y_D)[i] = y_ref[i] + hd_range(-0.05, 0.05);
        block_of(x, HF_B_Y_D_DOT)[i] = hd_range(-0.2, 0.2);
        block_of(x, HF_B_TAU_Y_D)[i] = hd_range(-10.0, 10.0);
        block_of(x, HF_B_TAU_Y_D_DOT)[i] = hd_range(-2.0, 2.0);
    }
}

static void set_inputs(const double *x) {
    double v[HF_N_REAL];
    int i;
    fmi2Status st;
    for (i = 0; i < n_input; ++i) v[i] = x[input_vr[i]];
    st = fmi.set_real(inst, input_vr, (size_t)n_input, v);
    HD_CHECK(st == fmi2OK, "fmi2SetReal of the inputs failed", (int)st);
}

static int inputs_finite(const double *x) {
    int i;
    for (i = 0; i < n_input; ++i) {
        if (!isfinite(x[input_vr[i]])) return 0;
    }
    return 1;
}

static int outputs_finite(const double *x) {
    int b;
    for (b = 0; b < N_BLOCKS; ++b) {
        if (HF_BLOCKS[b].kind == HF_OUTPUT &&
            !hd_all_finite(block_of((double *)x, b), HF_BLOCKS[b].size)) {
            return 0;
        }
    }
    return 1;
}

static int same_block(const double *a, const double *b, int block) {
    return memcmp(a + HF_BLOCKS[block].base, b + HF_BLOCKS[block].base,
                  sizeof(double) * (size_t)HF_BLOCKS[block].size) == 0;
}

/* a refused call: fmi2Error and no value, status or time changed */
static void expect_refused(fmi2Status st, const char *what, int status, double t) {
    double after[HF_N_REAL], time = -1.0;
    ++refused_other;
    HD_CHECK(st == fmi2Error, what, (int)st);
    get_all(after);
    HD_CHECK(memcmp(after, vals, sizeof after) == 0, "a refused call changed values", (int)st);
    HD_CHECK(get_status() == status, "a refused call changed the status", (int)st);
    HD_CHECK(fmi.get_real_status(inst, fmi2LastSuccessfulTime, &time) == fmi2OK && time == t,
             "a refused call changed the time", (int)st);
}

/* ---- one fmi2DoStep and its checks ------------------------------------------------------------- */
static int checked_do_step(double t, double period, int n, const double *inputs) {
    fmi2Status st = fmi.do_step(inst, t, n * period, fmi2True);
    int status, b, nonfinite_in = !inputs_finite(inputs);
    double out[HF_N_REAL];
    HD_CHECK(st == fmi2OK, "fmi2DoStep of whole periods failed", (int)st);
    memcpy(prev, vals, sizeof prev); /* the values before the step, with the inputs just set */
    for (b = 0; b < n_input; ++b) prev[input_vr[b]] = inputs[input_vr[b]];
    status = get_status();
    if (steps % 16 == 0) {
        get_all(vals);
    } else { /* the outputs only (a step changes nothing else: checked every 16th step) */
        memcpy(vals, prev, sizeof vals);
        st = fmi.get_real(inst, output_vr, (size_t)n_output, out);
        HD_CHECK(st == fmi2OK, "fmi2GetReal of the outputs failed", (int)st);
        for (b = 0; b < n_output; ++b) vals[output_vr[b]] = out[b];
    }
#ifdef HD_SABOTAGE /* the checks' own test: break what the FMU gave */
    if (HD_SABOTAGE == 1 && (status & HD_HOLDS) && n == 1) {
        block_of(vals, HF_B_Q_CMD)[0] = nextafter(block_of(vals, HF_B_Q_CMD)[0], INFINITY);
    } else if (HD_SABOTAGE == 2 && status == HD_OK) {
        block_of(vals, HF_B_Y)[0] = NAN;
    }
#endif
    ++steps;
    multi_steps += n > 1;
    for (b = 0; b < N_BITS; ++b) bit_count[b] += (status & STATUS_BITS[b]) != 0;
    HD_CHECK(status >= 0 && (status & ~HD_ALL_BITS) == 0, "unknown status bits", status);
    HD_CHECK(!(status & HD_INVALID_PARAMS), "step set INVALID_PARAMS", status);
    HD_CHECK(nonfinite_in ? status == HD_NONFINITE_INPUT : !(status & HD_NONFINITE_INPUT),
             "NONFINITE_INPUT is not exactly the inputs' non-finiteness", status);
    for (b = 0; b < N_BLOCKS; ++b) { /* inputs and parameters are not touched by a step */
        if (HF_BLOCKS[b].kind != HF_OUTPUT) {
            HD_CHECK(same_block(vals, prev, b), "fmi2DoStep changed an input or parameter",
                     status);
        }
    }
    if (!(status & HD_HOLDS)) {
        HD_CHECK(outputs_finite(vals), "step taken (not held) but an output is not finite", status);
        if (n == 1) {
            HD_CHECK(!(status & HD_VELOCITY_LIMIT) ==
                         !hd_exceeds(block_of(vals, HF_B_QDOT_D), HD_QDOT_MAX, HD_NQ),
                     "taken step: VELOCITY_LIMIT is not exactly |qdot_d| > QDOT_MAX", status);
            HD_CHECK(!(status & HD_JOINT_LIMIT) ==
                         !hd_outside(block_of(vals, HF_B_Q_CMD), HD_Q_MIN, HD_Q_MAX, HD_NQ),
                     "taken step: JOINT_LIMIT is not exactly q_cmd outside Q_MIN..Q_MAX", status);
            HD_CHECK(!hd_exceeds(block_of(vals, HF_B_QDOT_D), HD_QDOT_IMPLAUSIBLE, HD_NQ),
                     "taken step: a |qdot_d| above QDOT_IMPLAUSIBLE", status);
        } else { /* n steps, all taken, status or-ed: the last one's limits must show */
            HD_CHECK(!hd_exceeds(block_of(vals, HF_B_QDOT_D), HD_QDOT_MAX, HD_NQ) ||
                         (status & HD_VELOCITY_LIMIT),
                     "n steps: the last |qdot_d| > QDOT_MAX without VELOCITY_LIMIT", status);
            HD_CHECK(!hd_outside(block_of(vals, HF_B_Q_CMD), HD_Q_MIN, HD_Q_MAX, HD_NQ) ||
                         (status & HD_JOINT_LIMIT),
                     "n steps: the last q_cmd outside its limits without JOINT_LIMIT", status);
        }
        if (status == HD_OK) {
            ++steps_ok;
        } else {
            ++steps_warned;
        }
    } else {
        ++steps_held;
        if (n == 1) {
            HD_CHECK(!(status & (HD_VELOCITY_LIMIT | HD_JOINT_LIMIT)),
                     "held step with a limit bit", status);
            HD_CHECK(same_block(vals, prev, HF_B_Q_CMD),
                     "held step: q_cmd is not the previous command", status);
            HD_CHECK(same_block(vals, prev, HF_B_CHI_F), "held step: chi_f changed", status);
            HD_CHECK(hd_all_zero(block_of(vals, HF_B_QDOT_D), HD_NQ), "held: qdot_d not zero",
                     status);
            HD_CHECK(hd_all_zero(block_of(vals, HF_B_YDOT_D), HD_NY), "held: ydot_d not zero",
                     status);
        } else { /* the last of n steps was held (zero velocities) or taken (finite) */
            HD_CHECK(outputs_finite(vals) ||
                         (hd_all_zero(block_of(vals, HF_B_QDOT_D), HD_NQ) &&
                          hd_all_zero(block_of(vals, HF_B_YDOT_D), HD_NY)),
                     "n steps: last one neither taken nor held", status);
        }
    }
    return status;
}

/* FMU state: save, n steps, restore, the same n steps again: the same values bit for bit */
static void state_replay(double *t, double period, const double *inputs) {
    fmi2FMUstate saved = NULL, copy = NULL;
    double first[HF_N_REAL], t0 = *t;
    size_t size = 0;
    fmi2Byte *bytes;
    int k, n = 1 + hd_int(4);
    HD_CHECK(fmi.get_state(inst, &saved) == fmi2OK, "fmi2GetFMUstate failed", 0);
    HD_CHECK(fmi.serialized_size(inst, saved, &size) == fmi2OK && size > 0,
             "fmi2SerializedFMUstateSize failed", 0);
    bytes = malloc(size);
    HD_CHECK(fmi.serialize(inst, saved, bytes, size) == fmi2OK, "fmi2SerializeFMUstate failed",
             0);
    for (k = 0; k < n; ++k) {
        (void)checked_do_step(*t, period, 1, inputs);
        *t += period;
    }
    memcpy(first, vals, sizeof first);
    /* a damaged serialised state is refused */
    HD_CHECK(fmi.deserialize(inst, bytes, size - 1, &copy) == fmi2Error,
             "a short serialised state was accepted", 0);
    bytes[hd_int(8)] ^= 0x40;
    HD_CHECK(fmi.deserialize(inst, bytes, size, &copy) == fmi2Error,
             "a damaged serialised state was accepted", 0);
    HD_CHECK(copy == NULL, "a refused state was allocated", 0);
    HD_CHECK(fmi.set_state(inst, saved) == fmi2OK, "fmi2SetFMUstate failed", 0);
    get_all(vals); /* the saved outputs again */
    *t = t0;
    for (k = 0; k < n; ++k) {
        (void)checked_do_step(*t, period, 1, inputs);
        *t += period;
    }
    HD_CHECK(memcmp(first, vals, sizeof first) == 0, "steps replayed from a state differ", 0);
    HD_CHECK(fmi.free_state(inst, &saved) == fmi2OK && saved == NULL, "fmi2FreeFMUstate", 0);
    free(bytes);
    ++state_replays;
}

int main(int argc, char **argv) {
    static const fmi2CallbackFunctions callbacks = {logger, allocate, release, NULL, NULL};
    void *lib;
    long n_steps;
    int b;
    if (argc != 4) {
        fprintf(stderr, "usage: %s SEED N_STEPS NAME.so\n", argv[0]);
        return 2;
    }
    hd_seed((uint64_t)strtoull(argv[1], 0, 10));
    n_steps = strtol(argv[2], 0, 10);
    lib = dlopen(argv[3], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 3;
    }
#define LOAD(field, name) *(void **)(&fmi.field) = symbol(lib, name)
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(free_instance, "fmi2FreeInstance");
    LOAD(setup_experiment, "fmi2SetupExperiment");
    LOAD(enter_init, "fmi2EnterInitializationMode");
    LOAD(exit_init, "fmi2ExitInitializationMode");
    LOAD(terminate, "fmi2Terminate");
    LOAD(reset, "fmi2Reset");
    LOAD(get_real, "fmi2GetReal");
    LOAD(set_real, "fmi2SetReal");
    LOAD(get_integer, "fmi2GetInteger");
    LOAD(do_step, "fmi2DoStep");
    LOAD(get_real_status, "fmi2GetRealStatus");
    LOAD(get_state, "fmi2GetFMUstate");
    LOAD(set_state, "fmi2SetFMUstate");
    LOAD(free_state, "fmi2FreeFMUstate");
    LOAD(serialized_size, "fmi2SerializedFMUstateSize");
    LOAD(serialize, "fmi2SerializeFMUstate");
    LOAD(deserialize, "fmi2DeSerializeFMUstate");
    index_references();
    /* a wrong GUID is refused */
    HD_CHECK(fmi.instantiate("x", fmi2CoSimulation, "{0}", "", &callbacks, 0, 0) == NULL,
             "fmi2Instantiate accepted a wrong GUID", 0);

    while (steps < n_steps) {
        double start[HF_N_REAL], x[HF_N_REAL], q0[HD_NQ], q[HD_NQ], y_ref[HD_NY], target[HD_NQ];
        double t = 0.0, period;
        int len = 1 + hd_int(200), kind = hd_int(20), through = hd_chance(0.5), k, j, status;
        const double *s = HD_SPECIAL_Q[hd_int(HD_N_SPECIAL)];
        double eps = hd_chance(0.3) ? 0.0 : pow(10.0, hd_range(-12.0, -3.0));
        fmi2Status st;
        ++episodes;
        if (inst == NULL || hd_chance(0.03)) {
            if (inst != NULL) fmi.free_instance(inst);
            inst = fmi.instantiate(HF_MODEL, fmi2CoSimulation, HF_GUID, "", &callbacks, 0, 0);
            HD_CHECK(inst != NULL, "fmi2Instantiate failed", 0);
            if (inst == NULL) break;
            ++instantiations;
        } else {
            HD_CHECK(fmi.reset(inst) == fmi2OK, "fmi2Reset failed", 0);
            ++resets;
        }
        HD_CHECK(fmi.setup_experiment(inst, 0, 0.0, NAN, 0, 0.0) == fmi2Error,
                 "fmi2SetupExperiment accepted a NaN start time", 0);
        HD_CHECK(fmi.setup_experiment(inst, 0, 0.0, 0.0, 0, 0.0) == fmi2OK,
                 "fmi2SetupExperiment failed", 0);
        HD_CHECK(fmi.enter_init(inst) == fmi2OK, "fmi2EnterInitializationMode failed", 0);
        get_all(start);
        /* parameters: out of range (refused), then in range */
        if (hd_chance(0.3)) {
            random_params(start, x);
            mutate_params(x);
            set_params(param_vr, x, n_param);
        }
        random_params(start, x);
        set_params(param_vr, x, n_param);
        get_all(vals);
        period = block_of(vals, HF_B_PERIOD)[0];
        for (j = 0; j < HD_NY; ++j) {
            w_zero += block_of(vals, HF_B_W)[j] == 0.0;
            w_one += block_of(vals, HF_B_W)[j] == 1.0;
        }
        /* the initial q (sometimes not finite: refused) */
        random_q0(q0);
        if (hd_chance(0.1)) q0[hd_int(HD_NQ)] = hd_chance(0.5) ? NAN : INFINITY;
        memcpy(x, vals, sizeof x);
        for (j = 0; j < HD_NQ; ++j) block_of(x, HF_B_Q)[j] = q0[j];
        set_inputs(x);
        st = fmi.exit_init(inst);
        if (!hd_all_finite(q0, HD_NQ)) {
            ++init_refused_q;
            HD_CHECK(st == fmi2Error, "fmi2ExitInitializationMode accepted a non-finite q", (int)st);
            continue; /* fmi2Reset next */
        }
        status = get_status();
        HD_CHECK(st == ((status & HD_CLOSURE_NOT_CONVERGED) ? fmi2Warning : fmi2OK),
                 "fmi2ExitInitializationMode: status and return value disagree", status);
        init_warning += st == fmi2Warning;
        get_all(vals);
        HD_CHECK(memcmp(block_of(vals, HF_B_Q_CMD), q0, sizeof q0) == 0, "init: q_cmd != q0",
                 status);
        HD_CHECK(hd_all_zero(block_of(vals, HF_B_QDOT_D), HD_NQ), "init: qdot_d not zero",
                 status);
        for (j = 0; j < HD_NY; ++j) {
            double y = block_of(vals, HF_B_Y)[j];
            y_ref[j] = isfinite(y) ? y : 0.0;
        }
        for (j = 0; j < HD_NQ; ++j) {
            q[j] = q0[j];
            target[j] = s[j] + eps * hd_normal();
        }
        for (k = 0; k < len && steps < n_steps; ++k) {
            double q_meas[HD_NQ];
            int n = 1, special = 0;
            hd_step_index = steps;
            if (kind < 13) {
                for (j = 0; j < HD_NQ; ++j) q_meas[j] = q[j] + 1e-5 * hd_normal();
                if (hd_chance(0.02)) {
                    for (j = 0; j < HD_NQ; ++j) q_meas[j] = target[j];
                    special = 1;
                }
            } else if (kind < 18) {
                double u = (through ? 1.3 : 1.5) * (double)k / (double)len;
                if (!through && u > 1.0) u = 1.0;
                for (j = 0; j < HD_NQ; ++j) q_meas[j] = q0[j] + u * (target[j] - q0[j]);
                special = fabs(u - 1.0) < 0.05;
            } else {
                for (j = 0; j < HD_NQ; ++j) q_meas[j] = hd_range(-6.5, 6.5);
            }
            if (hd_chance(0.01)) q_meas[hd_int(HD_NQ)] = hd_chance(0.5) ? 1e300 : -DBL_MAX;
            special_steps += special;
            memcpy(x, vals, sizeof x);
            fill_inputs(x, q_meas, y_ref);
            if (hd_chance(kind < 13 ? 0.1 : 0.03)) {
                int m = 1 + hd_int(3);
                while (m-- > 0) x[input_vr[hd_int(n_input)]] = hd_hostile();
                ++injected_steps;
            }
            set_inputs(x);
            if (hd_chance(0.1) && isfinite(5.0 * period)) n = 2 + hd_int(4);
            if (!isfinite(t + n * period)) break; /* the clock would overflow: refused */
            status = checked_do_step(t, period, n, x);
            t += n * period;
            for (j = 0; j < HD_NQ; ++j) { /* the robot follows, at most 0.02 rad a step */
                double d = block_of(vals, HF_B_Q_CMD)[j] - q[j];
                if (isfinite(d)) q[j] += d > 0.02 ? 0.02 : d < -0.02 ? -0.02 : d;
            }
            /* refused calls in step mode: nothing changes */
            if (hd_chance(0.01)) {
                static const double bad[] = {NAN, INFINITY, -INFINITY, 0.0, -0.0, -DBL_MIN};
                double h = hd_chance(0.5) ? bad[hd_int(6)] : -period;
                if (hd_chance(0.3) && period >= 1e-300) h = 0.5 * period; /* not whole */
                if (hd_chance(0.2) && isfinite((HF_MAX_STEPS + 1.0) * period)) {
                    h = (HF_MAX_STEPS + 1.0) * period; /* too many periods */
                }
                ++refused_step_sizes;
                expect_refused(fmi.do_step(inst, t, h, fmi2True), "a bad step size accepted",
                               status, t);
            }
            if (hd_chance(0.01)) { /* a communication point that is not the FMU's time */
                static const double bad[] = {NAN, -NAN, INFINITY, -INFINITY};
                double tc;
                switch (hd_int(4)) {
                case 0: tc = bad[hd_int(4)]; break;
                case 1: tc = t - period; break; /* backwards */
                case 2: tc = t + period; break; /* ahead */
                default: tc = t + (hd_chance(0.5) ? 1e-4 : -1e-4) * period; break; /* > tolerance */
                }
                ++refused_times;
                expect_refused(fmi.do_step(inst, tc, period, fmi2True),
                               "a communication point off the FMU's time accepted", status, t);
            }
            if (hd_chance(0.01)) {
                double p[HF_N_REAL];
                int i, n_mut = 1 + hd_int(3);
                fmi2ValueReference vr[3];
                for (i = 0; i < n_mut; ++i) {
                    vr[i] = tunable_vr[hd_int(n_tunable)];
                    p[i] = hd_chance(0.8) ? invalid_value(&HF_BLOCKS[vr_block[vr[i]]].range,
                                                          vr_index[vr[i]], period)
                                          : hd_hostile();
                }
                set_params(vr, p, n_mut);
                get_all(vals);
            }
            if (hd_chance(0.005)) { /* values that cannot be set in step mode */
                fmi2ValueReference vr;
                double v = block_of(vals, HF_B_PERIOD)[0];
                switch (hd_int(3)) {
                case 0: vr = HF_BLOCKS[HF_B_PERIOD].base; break; /* fixed */
                case 1: vr = HF_BLOCKS[HF_B_Q_CMD].base; break;  /* an output */
                default: vr = HF_N_REAL + 7u; break;              /* unknown */
                }
                expect_refused(fmi.set_real(inst, &vr, 1, &v), "a value set that cannot be",
                               status, t);
            }
            if (hd_chance(0.01)) { /* a tunable change: w to 0 or 1 */
                fmi2ValueReference vr = HF_BLOCKS[HF_B_W].base + (unsigned)hd_int(HD_NY);
                double v = hd_chance(0.5) ? 0.0 : 1.0;
                set_params(&vr, &v, 1);
                get_all(vals);
                ++tunable_changes;
            }
            if (hd_chance(0.005)) state_replay(&t, period, x);
        }
        if (hd_chance(0.3)) {
            HD_CHECK(fmi.terminate(inst) == fmi2OK, "fmi2Terminate failed", 0);
            get_all(vals);
            HD_CHECK(fmi.do_step(inst, t, period, fmi2True) == fmi2Error,
                     "fmi2DoStep after fmi2Terminate accepted", 0);
            ++terminations;
        }
    }
    hd_step_index = -1;
    if (inst != NULL) fmi.free_instance(inst);
    HD_CHECK(allocations == frees, "allocations not freed", (int)(allocations - frees));
    dlclose(lib);
    printf("steps %ld\nepisodes %ld\nok %ld\nheld %ld\nwarned %ld\n", steps, episodes, steps_ok,
           steps_held, steps_warned);
    for (b = 0; b < N_BITS; ++b) printf("%s %ld\n", STATUS_NAMES[b], bit_count[b]);
    printf("multi_steps %ld\ninstantiations %ld\nresets %ld\nterminations %ld\n", multi_steps,
           instantiations, resets, terminations);
    printf("init_warning %ld\ninit_refused_q %ld\n", init_warning, init_refused_q);
    printf("set_params_ok %ld\nset_params_refused %ld\n", set_params_ok, set_params_refused);
    printf("refused_step_sizes %ld\nrefused_other %ld\ntunable_changes %ld\n", refused_step_sizes,
           refused_other, tunable_changes);
    printf("refused_times %ld\n", refused_times);
    printf("state_replays %ld\ninjected_steps %ld\nspecial_steps %ld\n", state_replays,
           injected_steps, special_steps);
    printf("w_zero %ld\nw_one %ld\nextreme_params %ld\n", w_zero, w_one, extreme_params);
    printf("log_ok %ld\nlog_warning %ld\nlog_error %ld\nallocations %ld\n", log_count[fmi2OK],
           log_count[fmi2Warning], log_count[fmi2Error], allocations);
    printf("violations %ld\n", hd_violations);
    return hd_violations == 0 ? 0 : 1;
}
