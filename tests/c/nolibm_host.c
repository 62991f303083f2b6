/* nolibm_host.c: an FMI 2.0 host built without -lm (tests/backends/fmu/test_fmu_backend.py).
 * It dlopens an FMU binary with RTLD_NOW (every symbol resolved at load: a libm symbol the
 * binary needs but does not link makes dlopen fail), instantiates it, initialises it and
 * takes ten controller periods. Prints "ok <status of the last step>" or why it failed.
 *
 * usage: nolibm_host BINARY GUID PERIOD */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category;
    fprintf(stderr, "fmu: %s\n", message);
}

int main(int argc, char **argv) {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *leave;
    fmi2DoStepTYPE *do_step;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, 0, 0};
    fmi2Component c;
    double period, t = 0.0;
    int k;
    if (argc != 4) return 2;
    period = atof(argv[3]);
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 1;
    }
    *(void **)&instantiate = dlsym(lib, "fmi2Instantiate");
    *(void **)&setup = dlsym(lib, "fmi2SetupExperiment");
    *(void **)&enter = dlsym(lib, "fmi2EnterInitializationMode");
    *(void **)&leave = dlsym(lib, "fmi2ExitInitializationMode");
    *(void **)&do_step = dlsym(lib, "fmi2DoStep");
    *(void **)&free_instance = dlsym(lib, "fmi2FreeInstance");
    if (!instantiate || !setup || !enter || !leave || !do_step || !free_instance) {
        printf("missing fmi2 functions\n");
        return 1;
    }
    c = instantiate("host", fmi2CoSimulation, argv[2], "", &callbacks, fmi2False, fmi2False);
    if (!c || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        enter(c) != fmi2OK || leave(c) != fmi2OK) {
        printf("instantiation or initialisation failed\n");
        return 1;
    }
    for (k = 0; k < 10; ++k, t += period) {
        if (do_step(c, t, period, fmi2True) != fmi2OK) {
            printf("fmi2DoStep failed at step %d\n", k);
            return 1;
        }
    }
    free_instance(c);
    printf("ok %d steps\n", k);
    return 0;
}
