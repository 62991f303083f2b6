/* closed_loop.c: a generated controller in a closed loop, the same program on the host and on
 * the emulated Cortex-M boards (tests/backends/c/test_embedded.py, benchmarks/float_accuracy.py).
 *
 * The robot follows the command: the q of step k is step k-1's q_cmd plus a disturbance read
 * from the input file. ed_names.h (written by the test) includes NAME.h and defines
 * ED(x) -> NAME_x and EDU(X) -> NAME_UPPER_X. All numbers are ED(num), as in the library.
 *
 * usage: closed_loop [IN OUT]   (default ed_in.bin ed_out.bin: the boards have no command line;
 *                                files go through semihosting to the host's folder)
 * IN:  int32 steps, ED(num) q0[NQ], then per step one ED(inputs) (its q: the disturbance)
 * OUT: int32 sizeof inputs, params, outputs, controller; int32 init status; per step one
 *      ED(outputs); the final state q_cmd[NQ], chi_f[NCHI]
 */
#include <stdint.h>
#include <stdio.h>

#include "ed_names.h"

static ED(controller) ctrl; /* static: the boards' stack stays small */
static ED(inputs) in, disturbance;
static ED(outputs) out;

static int get(void *p, size_t n, FILE *f) { return fread(p, 1, n, f) == n; }
static int put(const void *p, size_t n, FILE *f) { return fwrite(p, 1, n, f) == n; }

int main(int argc, char **argv) {
    const char *in_path = argc > 2 ? argv[1] : "ed_in.bin";
    const char *out_path = argc > 2 ? argv[2] : "ed_out.bin";
    ED(num) q0[EDU(NQ)], chi_f[EDU(NCHI)];
    int32_t steps, k, held = 0, head[5];
    int sizes[4], i;
    FILE *fin = fopen(in_path, "rb"), *fout = fopen(out_path, "wb");
    if (!fin || !fout) {
        puts("cannot open the data files");
        return 2;
    }
    if (!get(&steps, sizeof steps, fin) || !get(q0, sizeof q0, fin)) return 3;
    ED(sizes)(sizes);
    for (i = 0; i < 4; ++i) head[i] = (int32_t)sizes[i];
    head[4] = (int32_t)ED(init)(&ctrl, 0, q0);
    if (!put(head, sizeof head, fout)) return 4;
    for (i = 0; i < EDU(NQ); ++i) out.q_cmd[i] = q0[i];
    for (k = 0; k < steps; ++k) {
        if (!get(&disturbance, sizeof disturbance, fin)) return 3;
        in = disturbance;
        for (i = 0; i < EDU(NQ); ++i) in.q[i] = out.q_cmd[i] + disturbance.q[i];
        held += (ED(step)(&ctrl, &in, &out) & EDU(HOLDS)) != 0;
        if (!put(&out, sizeof out, fout)) return 4;
    }
    ED(get_state)(&ctrl, q0, chi_f);
    if (!put(q0, sizeof q0, fout) || !put(chi_f, sizeof chi_f, fout)) return 4;
    fclose(fin);
    fclose(fout);
    printf("sizes %d %d %d %d\n", sizes[0], sizes[1], sizes[2], sizes[3]);
    printf("steps %ld held %ld\n", (long)steps, (long)held);
    puts("done");
    return 0;
}
