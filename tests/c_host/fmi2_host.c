/*
 * fmi2_host: a minimal FMI 2.0 co-simulation host written in C, with no Python in it.
 *
 * It loads an extracted FMU's binaries/linux64/<id>.so with dlopen and drives one instance
 * through the standard calling sequence:
 *
 *   fmi2Instantiate (logger callback printing every message to stderr)
 *   fmi2SetupExperiment(start, stop)
 *   fmi2EnterInitializationMode, parameters set, fmi2ExitInitializationMode
 *   for k = 0..N:  inputs set (held), outputs read and printed, fmi2DoStep(t_k, h)  (not at k = N)
 *   fmi2Terminate, fmi2FreeInstance
 *
 * Usage:
 *   fmi2_host FMU_DIR MODEL_ID GUID START H N [SPEC ...]
 *
 * FMU_DIR is the extracted FMU (the folder holding modelDescription.xml); t_k = START + k H.
 * Each SPEC is one of
 *   p:VR=VALUE   Real parameter, set in initialisation mode     (fmi2SetReal)
 *   b:VR=0|1     Boolean parameter, set in initialisation mode  (fmi2SetBoolean)
 *   u:VR=VALUE   Real input, set before every output read and step (held over the step)
 *   y:VR         Real output, read at every communication point
 *
 * Standard output: one line per communication point, "t y1 y2 ..." with %.17g (round-trip exact).
 * Standard error: the FMU's log messages as "[STATUS] instance (category): message".
 * Exit status: 0 if every call returned fmi2OK or fmi2Warning and no message had status
 * fmi2Error or worse; 1 otherwise; 2 for a usage or loading error.
 */

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The FMI 2.0 types this host needs (ABI of fmi2TypesPlatform.h / fmi2FunctionTypes.h). */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef void (*FreeInstance)(fmi2Component);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                      fmi2Boolean, fmi2Real);
typedef fmi2Status (*ComponentCall)(fmi2Component);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t,
                              const fmi2Real *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference *, size_t,
                                 const fmi2Boolean *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static const char *STATUS[] = {"OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"};
static int worst_logged = fmi2OK;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    if ((int)status > worst_logged) worst_logged = (int)status;
    fprintf(stderr, "[%s] %s (%s): ", (unsigned)status < 6 ? STATUS[status] : "?",
            instance ? instance : "", category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message ? message : "", args);  /* FMI: message is a printf format */
    va_end(args);
    fputc('\n', stderr);
}

#define MAX_SPECS 64

typedef struct {
    fmi2ValueReference vr[MAX_SPECS];
    double value[MAX_SPECS];
    size_t n;
} Values;

static void *symbol(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "fmi2_host: %s: not exported by the FMU (%s)\n", name, dlerror());
        exit(2);
    }
    return f;
}

static int parse_spec(const char *spec, Values *p, Values *b, Values *u, Values *y)
{
    Values *dst;
    unsigned vr;
    double value = 0.0;
    char kind;
    if (strlen(spec) < 3 || spec[1] != ':') return 0;
    kind = spec[0];
    dst = kind == 'p' ? p : kind == 'b' ? b : kind == 'u' ? u : kind == 'y' ? y : NULL;
    if (dst == NULL || dst->n == MAX_SPECS) return 0;
    if (kind == 'y') {
        if (sscanf(spec + 2, "%u", &vr) != 1) return 0;
    } else if (sscanf(spec + 2, "%u=%lf", &vr, &value) != 2) {
        return 0;
    }
    dst->vr[dst->n] = vr;
    dst->value[dst->n] = value;
    dst->n++;
    return 1;
}

/* Report a failed call; returns 1 if the host must stop. */
static int failed(const char *what, fmi2Status status, double t)
{
    if (status == fmi2OK || status == fmi2Warning) return 0;
    fprintf(stderr, "fmi2_host: %s returned %s at t = %.17g\n", what,
            (unsigned)status < 6 ? STATUS[status] : "?", t);
    return 1;
}

int main(int argc, char **argv)
{
    Values p = {{0}, {0}, 0}, b = {{0}, {0}, 0}, u = {{0}, {0}, 0}, y = {{0}, {0}, 0};
    fmi2Boolean bools[MAX_SPECS];
    fmi2Real out[MAX_SPECS];
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    char path[4096], resources[4096];
    double start, h;
    long n_steps, k;
    size_t j;
    int rc = 0;
    void *lib;
    fmi2Component c;

    if (argc < 7) {
        fprintf(stderr, "usage: %s FMU_DIR MODEL_ID GUID START H N [p:VR=V|b:VR=0|1|u:VR=V|y:VR ...]\n",
                argv[0]);
        return 2;
    }
    start = atof(argv[4]);
    h = atof(argv[5]);
    n_steps = atol(argv[6]);
    for (int a = 7; a < argc; a++) {
        if (!parse_spec(argv[a], &p, &b, &u, &y)) {
            fprintf(stderr, "fmi2_host: %s: expected p:VR=VALUE, b:VR=0|1, u:VR=VALUE or y:VR\n",
                    argv[a]);
            return 2;
        }
    }
    for (j = 0; j < b.n; j++) bools[j] = b.value[j] != 0.0;

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi2_host: dlopen %s: %s\n", path, dlerror());
        return 2;
    }
    Instantiate instantiate = (Instantiate)symbol(lib, "fmi2Instantiate");
    FreeInstance free_instance = (FreeInstance)symbol(lib, "fmi2FreeInstance");
    SetupExperiment setup = (SetupExperiment)symbol(lib, "fmi2SetupExperiment");
    ComponentCall enter_init = (ComponentCall)symbol(lib, "fmi2EnterInitializationMode");
    ComponentCall exit_init = (ComponentCall)symbol(lib, "fmi2ExitInitializationMode");
    ComponentCall terminate = (ComponentCall)symbol(lib, "fmi2Terminate");
    SetReal set_real = (SetReal)symbol(lib, "fmi2SetReal");
    GetReal get_real = (GetReal)symbol(lib, "fmi2GetReal");
    SetBoolean set_boolean = (SetBoolean)symbol(lib, "fmi2SetBoolean");
    DoStep do_step = (DoStep)symbol(lib, "fmi2DoStep");

    c = instantiate("host", fmi2CoSimulation, argv[3], resources, &callbacks, 0, 1);
    if (c == NULL) {
        fprintf(stderr, "fmi2_host: fmi2Instantiate failed\n");
        return 1;
    }
    if (failed("fmi2SetupExperiment", setup(c, 0, 0.0, start, 1, start + n_steps * h), start) ||
        failed("fmi2EnterInitializationMode", enter_init(c), start) ||
        (p.n && failed("fmi2SetReal (parameters)", set_real(c, p.vr, p.n, p.value), start)) ||
        (b.n && failed("fmi2SetBoolean (parameters)", set_boolean(c, b.vr, b.n, bools), start)) ||
        failed("fmi2ExitInitializationMode", exit_init(c), start)) {
        rc = 1;
    }
    for (k = 0; rc == 0 && k <= n_steps; k++) {
        double t = start + k * h;  /* from k, never t += h */
        if (u.n && failed("fmi2SetReal (inputs)", set_real(c, u.vr, u.n, u.value), t)) {
            rc = 1;
            break;
        }
        if (y.n && failed("fmi2GetReal", get_real(c, y.vr, y.n, out), t)) {
            rc = 1;
            break;
        }
        printf("%.17g", t);
        for (j = 0; j < y.n; j++) printf(" %.17g", out[j]);
        putchar('\n');
        if (k < n_steps && failed("fmi2DoStep", do_step(c, t, h, 1), t)) rc = 1;
    }
    if (failed("fmi2Terminate", terminate(c), start + n_steps * h)) rc = 1;
    free_instance(c);
    fflush(stdout);
    /* The library is not dlclose'd: pythonfmu's embedded interpreter lives as long as the process. */
    if (worst_logged >= fmi2Error) rc = 1;
    return rc;
}
