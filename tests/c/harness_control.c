/* harness_control.c: one deliberate bug per mode, so that tests/backends/test_hostile_inputs.py can show
 * that its sanitizer and valgrind runs (flags, options, report scan) do catch each kind.
 *
 * usage: harness_control ok|overflow|uninit|leak|signed
 */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv) {
    volatile int big = INT_MAX;
    double *x = malloc(4 * sizeof *x);
    double sum = 0.0;
    int i;
    if (argc != 2 || x == 0) return 2;
    if (strcmp(argv[1], "uninit") != 0) {
        for (i = 0; i < 4; ++i) x[i] = (double)i;
    }
    for (i = 0; i < 4; ++i) sum += x[i];
    if (strcmp(argv[1], "overflow") == 0) sum += x[4]; /* heap read past the block */
    if (strcmp(argv[1], "uninit") == 0 && isfinite(sum)) puts("finite"); /* branch on garbage */
    if (strcmp(argv[1], "signed") == 0) sum += (double)(big + argc); /* signed int overflow */
    if (strcmp(argv[1], "leak") != 0) free(x);
    printf("sum %g\n", sum);
    return 0;
}
