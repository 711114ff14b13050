"""Two tiny native FMI 2.0 co-simulation FMUs in C, built in a test's folder: a plant and a
controller with the mbss interface (plant y, v, i, contact, inputs e, f_d; controller inputs y,
v, i, output e), so that the compiled loop is tested on FMUs that run no Python (the GIL
released), with failures on demand: the plant's doStep returns fmi2Discard from ``fail_at``,
logs an fmi2Error message (returning fmi2OK) from ``log_at``, outputs a NaN from ``nan_at``,
reports contact from ``contact_at`` (times in s; 1e300: never). The dynamics are an arbitrary
discrete map: the tests compare two loops, not physics.
"""

from __future__ import annotations

import subprocess
import uuid
import zipfile
from pathlib import Path

SOURCE = r"""
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
typedef void *C; typedef unsigned int VR; typedef int S;
typedef void (*Logger)(void *, const char *, S, const char *, const char *, ...);
typedef struct { Logger logger; void *alloc; void *free_; void *step_finished; void *env; } CB;
typedef struct { double r[16]; int b[4]; CB cb; char name[64]; double t; } M;
#define EXPORT __attribute__((visibility("default")))
#ifdef PLANT
enum { Y, V, I, E, FD, FAIL, LOG, NAN_AT, CONTACT_AT, Y0, NR };
#define ID "CloopPlant"
#else
enum { Y, V, I, E, K1, K2, K3, NR };
#define ID "CloopController"
#endif
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT S fmi2SetDebugLogging(C c, int on, size_t n, const char *const cat[]) { return 0; }
static void defaults(M *m) {
    memset(m->r, 0, sizeof m->r); memset(m->b, 0, sizeof m->b); m->t = 0;
#ifdef PLANT
    m->r[Y0] = 0.065; m->r[Y] = 0.065; m->r[I] = 0.8; m->r[E] = 8.0;
    m->r[FAIL] = m->r[LOG] = m->r[NAN_AT] = m->r[CONTACT_AT] = 1e300;
#else
    m->r[Y] = 0.06; m->r[I] = 0.8; m->r[K1] = 4268.07; m->r[K2] = 242.6; m->r[K3] = -281.67;
#endif
}
EXPORT C fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                         const CB *cb, int vis, int log) {
    M *m = calloc(1, sizeof(M)); m->cb = *cb; strncpy(m->name, name, 63); defaults(m);
    return m;
}
EXPORT void fmi2FreeInstance(C c) { free(c); }
EXPORT S fmi2SetupExperiment(C c, int tol, double t, double start, int st, double stop) {
    ((M *)c)->t = start; return 0; }
EXPORT S fmi2EnterInitializationMode(C c) { return 0; }
EXPORT S fmi2ExitInitializationMode(C c) {
#ifdef PLANT
    M *m = c; m->r[Y] = m->r[Y0];
#endif
    return 0; }
EXPORT S fmi2Terminate(C c) { return 0; }
EXPORT S fmi2Reset(C c) { defaults(c); return 0; }
static double out(M *m, VR vr) {
#ifndef PLANT
    if (vr == E)
        return 8.0 + m->r[K1] * (m->r[Y] - 0.06) + m->r[K2] * m->r[V] + m->r[K3] * (m->r[I] - 0.8);
#endif
    return m->r[vr]; }
EXPORT S fmi2GetReal(C c, const VR vr[], size_t n, double v[]) {
    for (size_t j = 0; j < n; j++) { if (vr[j] >= NR) return 3; v[j] = out(c, vr[j]); }
    return 0; }
EXPORT S fmi2SetReal(C c, const VR vr[], size_t n, const double v[]) {
    for (size_t j = 0; j < n; j++) { if (vr[j] >= NR) return 3; ((M *)c)->r[vr[j]] = v[j]; }
    return 0; }
EXPORT S fmi2GetBoolean(C c, const VR vr[], size_t n, int v[]) {
    for (size_t j = 0; j < n; j++) { if (vr[j] != 100) return 3; v[j] = ((M *)c)->b[0]; }
    return 0; }
EXPORT S fmi2SetBoolean(C c, const VR vr[], size_t n, const int v[]) { return 3; }
EXPORT S fmi2GetInteger(C c, const VR vr[], size_t n, int v[]) { return 3; }
EXPORT S fmi2SetInteger(C c, const VR vr[], size_t n, const int v[]) { return 3; }
EXPORT S fmi2GetString(C c, const VR vr[], size_t n, const char *v[]) { return 3; }
EXPORT S fmi2SetString(C c, const VR vr[], size_t n, const char *const v[]) { return 3; }
EXPORT S fmi2DoStep(C c, double t, double h, int no_prior) {
    M *m = c;
#ifdef PLANT
    double *r = m->r;
    if (t >= r[FAIL]) return 2;
    if (t >= r[LOG]) m->cb.logger(m->cb.env, m->name, 3, "logStatusError", "asked to fail");
    double y = r[Y], v = r[V], i = r[I];
    r[Y] = y + h * v;
    r[V] = v + h * (9.8 - 0.05 * i * i / (y * y) + 5.0 * r[FD]);
    r[I] = i + h * (y / 0.5) * (r[E] - 10.0 * i);
    if (t + h >= r[NAN_AT]) r[Y] = NAN;
    m->b[0] = t + h >= r[CONTACT_AT];
#endif
    m->t = t + h; return 0; }
#define NOPE(f, ...) EXPORT S f(__VA_ARGS__) { return 3; }
NOPE(fmi2GetFMUstate, C c, void **s) NOPE(fmi2SetFMUstate, C c, void *s)
NOPE(fmi2FreeFMUstate, C c, void **s) NOPE(fmi2SerializedFMUstateSize, C c, void *s, size_t *n)
NOPE(fmi2SerializeFMUstate, C c, void *s, char *b, size_t n)
NOPE(fmi2DeSerializeFMUstate, C c, const char *b, size_t n, void **s)
NOPE(fmi2GetDirectionalDerivative, C c, const VR *a, size_t na, const VR *b, size_t nb,
     const double *dv, double *dz)
NOPE(fmi2SetRealInputDerivatives, C c, const VR *vr, size_t n, const int *o, const double *v)
NOPE(fmi2GetRealOutputDerivatives, C c, const VR *vr, size_t n, const int *o, double *v)
NOPE(fmi2CancelStep, C c) NOPE(fmi2GetStatus, C c, int k, int *v)
NOPE(fmi2GetRealStatus, C c, int k, double *v) NOPE(fmi2GetIntegerStatus, C c, int k, int *v)
NOPE(fmi2GetBooleanStatus, C c, int k, int *v)
NOPE(fmi2GetStringStatus, C c, int k, const char **v)
"""

_PLANT_VARS = [("y", 0, "output", "0.065"), ("v", 1, "output", "0"), ("i", 2, "output", "0.8"),
               ("e", 3, "input", "8"), ("f_d", 4, "input", "0"),
               ("fail_at", 5, "parameter", "1e300"), ("log_at", 6, "parameter", "1e300"),
               ("nan_at", 7, "parameter", "1e300"), ("contact_at", 8, "parameter", "1e300"),
               ("y_start", 9, "parameter", "0.065")]
_CONTROLLER_VARS = [("y", 0, "input", "0.06"), ("v", 1, "input", "0"), ("i", 2, "input", "0.8"),
                    ("e", 3, "output", None), ("K1", 4, "parameter", "4268.07"),
                    ("K2", 5, "parameter", "242.6"), ("K3", 6, "parameter", "-281.67")]


def _variable(name, vr, causality, start) -> str:
    variability = "fixed" if causality == "parameter" else "continuous"
    initial = ' initial="exact"' if causality == "parameter" else (
        ' initial="calculated"' if causality == "output" and start is None else "")
    real = "<Real/>" if start is None or causality == "output" else f'<Real start="{start}"/>'
    return (f'<ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{variability}"{initial}>{real}</ScalarVariable>')


def _model_description(name: str, variables, contact: bool) -> str:
    rows = [_variable(*v) for v in variables]
    if contact:
        rows.append('<ScalarVariable name="contact" valueReference="100" causality="output" '
                    'variability="discrete"><Boolean/></ScalarVariable>')
    outputs = [j + 1 for j, v in enumerate(variables) if v[2] == "output"]
    outputs += [len(variables) + 1] if contact else []
    structure = "".join(f'<Unknown index="{j}"/>' for j in outputs)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" '
            f'modelName="{name}" guid="{{{uuid.uuid4()}}}" generationTool="mbss test C FMU">'
            f'<CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize='
            f'"true"/><ModelVariables>{"".join(rows)}</ModelVariables><ModelStructure>'
            f'<Outputs>{structure}</Outputs></ModelStructure></fmiModelDescription>')


def build_native_pair(folder: Path) -> dict[str, Path]:
    """``{"CloopPlant": path, "CloopController": path}``: both FMUs built into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    src = folder / "cloop_fmu.c"
    src.write_text(SOURCE)
    paths = {}
    for name, define, variables in (("CloopPlant", "-DPLANT", _PLANT_VARS),
                                    ("CloopController", "-DCONTROLLER", _CONTROLLER_VARS)):
        lib = folder / f"{name}.so"
        subprocess.run(["cc", "-std=c99", "-O2", "-fPIC", "-shared", define, str(src), "-o",
                        str(lib), "-lm"], check=True, capture_output=True)
        path = paths[name] = folder / f"{name}.fmu"
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("modelDescription.xml",
                       _model_description(name, variables, contact=name == "CloopPlant"))
            z.write(lib, f"binaries/linux64/{name}.so")
    return paths
