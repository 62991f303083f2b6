/* fri_loop.c: the generated cylinder_lwr controller in a 1 kHz loop, as it would sit next to
 * the LWR's FRI (docs/c_backend.md). The robot is a stand-in: the LWR's joint impedance
 * (eq. 12) at equilibrium, q = q_cmd + K_q^-1 tau_ext, and a hand pushing joint 2 for 1 s.
 *
 *   python cli.py compile specs/cylinder_lwr.yaml --target c --out generated/cylinder_lwr_c
 *   cc -std=c99 -O2 -Igenerated/cylinder_lwr_c docs/examples/fri_loop.c \
 *      generated/cylinder_lwr_c/libcylinder_lwr.a -lm -o fri_loop && ./fri_loop
 */
#include <math.h>
#include <stdio.h>

#include "cylinder_lwr.h"

#define STEPS 4000 /* 4 s at 1 kHz */
#define MAX_HELD 10 /* consecutive held steps before the loop stops the robot */

/* the stand-in robot: measured q and tau_ext for the command last sent */
static void robot(const double q_cmd[CYLINDER_LWR_NQ], double t, const cylinder_lwr_params *p,
                  double q[CYLINDER_LWR_NQ], double tau_ext[CYLINDER_LWR_NQ]) {
    int i;
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        tau_ext[i] = (i == 1 && t >= 1.0 && t < 2.0) ? 5.0 : 0.0; /* [N*m] a push on joint 2 */
        q[i] = q_cmd[i] + tau_ext[i] / p->joint_stiffness[i];
    }
}

int main(void) {
    const double q0[CYLINDER_LWR_NQ] = {0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0};
    cylinder_lwr_controller ctrl; /* all the controller's memory: no heap */
    cylinder_lwr_inputs in;
    cylinder_lwr_outputs out;
    double y0[CYLINDER_LWR_NY], sent[CYLINDER_LWR_NQ], max_dev = 0.0, end_dev = 0.0;
    long k, held = 0, limited = 0, taken = 0;
    int i, status, run = 1;

    status = cylinder_lwr_init(&ctrl, 0, q0); /* spec parameters; closes the loop at q0 */
    if (status & (CYLINDER_LWR_HOLDS | CYLINDER_LWR_INVALID_PARAMS)) {
        printf("init failed: status %d\n", status);
        return 1;
    }
    for (i = 0; i < CYLINDER_LWR_NY; ++i) {
        y0[i] = ctrl.init_out.y[i]; /* hold the outputs where they are */
        in.y_d[i] = y0[i];
        in.y_d_dot[i] = 0.0;
        in.tau_y_d[i] = 0.0;
        in.tau_y_d_dot[i] = 0.0;
    }
    for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
        sent[i] = q0[i];
    }
    for (k = 0; k < STEPS && run; ++k) {
        double t = (double)k * ctrl.params.period;
        robot(sent, t, &ctrl.params, in.q, in.tau_ext); /* FRI: receive */
        status = cylinder_lwr_step(&ctrl, &in, &out);
        if (status & CYLINDER_LWR_HOLDS) {
            /* held: out.q_cmd is the previous command and the velocities are zero; a few in
             * a row (e.g. the loop no longer closes) and the robot is stopped instead */
            run = ++held < MAX_HELD;
        } else {
            held = 0;
            ++taken;
        }
        if (status & (CYLINDER_LWR_VELOCITY_LIMIT | CYLINDER_LWR_JOINT_LIMIT)) {
            ++limited; /* too fast, or outside the joint range: FRI would refuse it, so stop */
            run = 0;
        }
        for (i = 0; i < CYLINDER_LWR_NQ; ++i) {
            sent[i] = out.q_cmd[i]; /* FRI: send */
        }
        if (t >= 1.0 && t < 2.0) {
            double dev = fabs(out.y[CYLINDER_LWR_ROW_CYL_H] - y0[CYLINDER_LWR_ROW_CYL_H]);
            max_dev = dev > max_dev ? dev : max_dev;
        }
        end_dev = fabs(out.y[CYLINDER_LWR_ROW_CYL_H] - y0[CYLINDER_LWR_ROW_CYL_H]);
    }
    printf("steps %ld taken %ld held %ld limited %ld\n", k, taken, held, limited);
    printf("h yields %.3f mm under the push and is back to %.3g mm after it\n", 1e3 * max_dev,
           1e3 * end_dev);
    return run ? 0 : 1;
}
