/* The floor of the FMI calls themselves: the same macro step as the benchmark's other
 * loops (per FMU: set inputs, doStep, get outputs; every FMU at the base step), written
 * in C. Built and run by benchmarks/overhead.py.
 *
 * Plan file (text): "fmus N" then N lines "so_path guid resource_uri n_in vr... n_out vr...",
 * then "links M" and M lines "dst_fmu dst_input_index src_fmu src_output_index".
 * Usage: c_floor PLAN STEPS H  -> prints the mean ns per macro step.
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2Component c;
    fmi2DoStepTYPE *doStep;
    fmi2SetRealTYPE *setReal;
    fmi2GetRealTYPE *getReal;
    int n_in, n_out;
    fmi2ValueReference vin[64], vout[64];
    double in[64], out[64];
} fmu_t;

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)s; (void)c; (void)m;
}

/* The measured loop, a function of its own so that callgrind can count it alone
 * (benchmarks/overhead.py --callgrind, --toggle-collect=run_steps). */
static __attribute__((noinline)) void run_steps(fmu_t *fmus, int n, int (*links)[4], int m, long steps, double h) {
    for (long s = 0; s < steps; s++) {
        double t = (double)s * h;
        for (int i = 0; i < m; i++) fmus[links[i][0]].in[links[i][1]] = fmus[links[i][2]].out[links[i][3]];
        for (int i = 0; i < n; i++) {
            fmu_t *u = &fmus[i];
            if (u->n_in) u->setReal(u->c, u->vin, (size_t)u->n_in, u->in);
            u->doStep(u->c, t, h, fmi2True);
            if (u->n_out) u->getReal(u->c, u->vout, (size_t)u->n_out, u->out);
        }
    }
}

int main(int argc, char **argv) {
    if (argc < 4) return 2;
    FILE *f = fopen(argv[1], "r");
    long steps = atol(argv[2]);
    double h = atof(argv[3]);
    int n, m;
    char word[64];
    if (!f || fscanf(f, "%63s %d", word, &n) != 2) return 3;
    fmu_t *fmus = calloc((size_t)n, sizeof(fmu_t));
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    for (int i = 0; i < n; i++) {
        char so[4096], guid[256], res[4096];
        if (fscanf(f, "%4095s %255s %4095s %d", so, guid, res, &fmus[i].n_in) != 4) return 4;
        for (int j = 0; j < fmus[i].n_in; j++) fscanf(f, "%u", &fmus[i].vin[j]);
        fscanf(f, "%d", &fmus[i].n_out);
        for (int j = 0; j < fmus[i].n_out; j++) fscanf(f, "%u", &fmus[i].vout[j]);
        void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
        if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 5; }
        fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
        fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment");
        fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
        fmi2ExitInitializationModeTYPE *exit_ = (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
        fmus[i].doStep = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
        fmus[i].setReal = (fmi2SetRealTYPE *)dlsym(lib, "fmi2SetReal");
        fmus[i].getReal = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
        char name[32];
        snprintf(name, sizeof name, "fmu%d", i);
        fmus[i].c = inst(name, fmi2CoSimulation, guid, res, &cb, fmi2False, fmi2False);
        if (!fmus[i].c) return 6;
        setup(fmus[i].c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        enter(fmus[i].c);
        exit_(fmus[i].c);
    }
    if (fscanf(f, "%63s %d", word, &m) != 2) return 7;
    int (*links)[4] = calloc((size_t)(m > 0 ? m : 1), sizeof *links);
    for (int i = 0; i < m; i++) fscanf(f, "%d %d %d %d", &links[i][0], &links[i][1], &links[i][2], &links[i][3]);
    fclose(f);
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    run_steps(fmus, n, links, m, steps, h);
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)steps;
    printf("%.1f\n", ns);
    return 0;
}
