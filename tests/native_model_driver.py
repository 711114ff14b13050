"""A test driver for the native model files (fmu_src/native/models) without the FMI glue.

:func:`compile_model` compiles one model file with the shared model files, the numerics and a
small C driver (below) into a shared library; :class:`NativeModel` drives it through ctypes
over the MbssModel API (mbss_model.h): the start values from the table, ``reset``,
``exit_initialization``, ``calculate_outputs``, ``do_step``, the data copied as the FMU state.
The variable table ``<Name>_vars.h`` is the build's (harness.native_sources), generated from
the Python registry's VARIABLES, so the names, value references and starts are the pythonfmu
editions'.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

from harness.native_sources import model_files, variables_header
from harness.registry import FMU_SOURCES

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ROOT / "fmu_src" / "native"
MODELS = NATIVE / "models"
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-fPIC")

DRIVER = r"""
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "mbss_model.h"

struct MbssLogger { int debug; };
static struct MbssLogger LOGGER = {0};
static char LOG[1 << 16];
static size_t LOG_LEN = 0;

void mbss_log(MbssLogger *log, MbssStatus status, const char *fmt, ...) {
    char text[4096];
    va_list args;
    (void)log;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    if (LOG_LEN + strlen(text) + 8 < sizeof LOG)
        LOG_LEN += (size_t)snprintf(LOG + LOG_LEN, sizeof LOG - LOG_LEN, "%d|%s\n", (int)status,
                                    text);
}
int mbss_log_debug_on(const MbssLogger *log) { return log->debug; }

const char *drv_log(void) { return LOG; }
void drv_clear_log(void) { LOG_LEN = 0; LOG[0] = '\0'; }
size_t drv_size(void) { return MBSS_MODEL.data_size; }
size_t drv_n(void) { return MBSS_MODEL.n_variables; }
const char *drv_name(size_t k) { return MBSS_MODEL.variables[k].name; }
const char *drv_identifier(void) { return MBSS_MODEL.identifier; }
int drv_type(size_t k) { return (int)MBSS_MODEL.variables[k].type; }

void drv_set(void *data, size_t vr, double value) {
    const MbssVariable *v = &MBSS_MODEL.variables[vr];
    if (v->type == MBSS_REAL) *(double *)((char *)data + v->offset) = value;
    else *(int *)((char *)data + v->offset) = value != 0.0;
}
double drv_get(const void *data, size_t vr) {
    const MbssVariable *v = &MBSS_MODEL.variables[vr];
    if (v->type == MBSS_REAL) return *(const double *)((const char *)data + v->offset);
    return (double)*(const int *)((const char *)data + v->offset);
}
void drv_reset(void *data) {
    size_t k;
    memset(data, 0, MBSS_MODEL.data_size);
    for (k = 0; k < MBSS_MODEL.n_variables; k++) drv_set(data, k, MBSS_MODEL.variables[k].start);
    MBSS_MODEL.reset(data);
}
void *drv_new(void) {
    void *data = malloc(MBSS_MODEL.data_size);
    drv_reset(data);
    return data;
}
void drv_free(void *data) { free(data); }
void drv_copy(void *to, const void *from) { memcpy(to, from, MBSS_MODEL.data_size); }
int drv_exit(void *data) { return (int)MBSS_MODEL.exit_initialization(data, &LOGGER); }
int drv_outputs(void *data, int in_init) {
    return (int)MBSS_MODEL.calculate_outputs(data, in_init, &LOGGER);
}
int drv_step(void *data, double t, double h) {
    return (int)MBSS_MODEL.do_step(data, t, h, &LOGGER);
}
"""

DRIVER_MAIN = r"""
/* a standalone run for the sanitizer build: the defaults over 200 steps and a state copy, then
   every parameter and input in turn set to NaN, inf, 0, -1e300 and 1e300 (refusals, designs
   out of range, messages) with a step after initialisation */
#include <math.h>
int main(void) {
    static const double odd[5] = {NAN, INFINITY, 0.0, -1e300, 1e300};
    void *a = drv_new(), *b = drv_new();
    size_t k, j;
    int n;
    drv_outputs(a, 1);
    if (drv_exit(a) != 0) return 1;
    for (n = 0; n < 200; n++) {
        drv_outputs(a, 0);
        if (drv_step(a, n * 1e-3, 1e-3) != 0) return 2;
    }
    drv_copy(b, a);
    drv_step(b, 0.2, 0.5);
    drv_outputs(b, 0);
    for (k = 0; k < MBSS_MODEL.n_variables; k++) {
        MbssCausality c = MBSS_MODEL.variables[k].causality;
        if (c != MBSS_PARAMETER && c != MBSS_INPUT) continue;
        for (j = 0; j < 5; j++) {
            drv_reset(b);
            drv_set(b, k, odd[j]);
            drv_outputs(b, 1);
            drv_exit(b);
            drv_outputs(b, 0);
            drv_step(b, 0.0, 1e-2);
            drv_outputs(b, 0);
        }
    }
    drv_free(a);
    drv_free(b);
    return 0;
}
"""


def compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def compile_model(name: str, out: Path, *, extra=(), main=False) -> Path:
    """Compile model ``name`` with the files the build ships with it (the shared model files,
    the numerics, the generated ``<Name>_vars.h``) and the driver in ``out``; returns the
    shared library (or the executable, ``main``). Raises on a compiler warning."""
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}_vars.h").write_text(variables_header(FMU_SOURCES[name]))
    (out / "driver.c").write_text(DRIVER + (DRIVER_MAIN if main else ""))
    target = out / (name if main else f"lib{name}.so")
    sources = [*(p for p in model_files(name) if p.suffix == ".c"), out / "driver.c"]
    cmd = [compiler(), *CFLAGS, *extra, *([] if main else ["-shared"]), f"-I{out}",
           f"-I{NATIVE}", f"-I{MODELS}", *map(str, sources), "-o", str(target), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode or done.stderr.strip():
        raise AssertionError(f"{' '.join(cmd)}\n{done.stderr}")
    return target


class NativeModel:
    """One instance of a compiled model: values by name, the API calls, log messages."""

    def __init__(self, lib: Path):
        self.lib = lib = ctypes.CDLL(str(lib))
        lib.drv_new.restype = ctypes.c_void_p
        lib.drv_log.restype = ctypes.c_char_p
        lib.drv_name.restype = ctypes.c_char_p
        lib.drv_get.restype = ctypes.c_double
        lib.drv_get.argtypes = (ctypes.c_void_p, ctypes.c_size_t)
        lib.drv_set.argtypes = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double)
        lib.drv_step.argtypes = (ctypes.c_void_p, ctypes.c_double, ctypes.c_double)
        for fn in ("drv_exit", "drv_free", "drv_reset"):
            getattr(lib, fn).argtypes = (ctypes.c_void_p,)
        lib.drv_outputs.argtypes = (ctypes.c_void_p, ctypes.c_int)
        lib.drv_copy.argtypes = (ctypes.c_void_p, ctypes.c_void_p)
        lib.drv_size.restype = ctypes.c_size_t
        self.vr = {lib.drv_name(k).decode(): k for k in range(lib.drv_n())}
        self.data = lib.drv_new()
        lib.drv_clear_log()
        self.initialised = False

    def __del__(self):
        if getattr(self, "data", None):
            self.lib.drv_free(self.data)

    def set(self, **values) -> None:
        for name, value in values.items():
            self.lib.drv_set(self.data, self.vr[name], float(value))

    def get(self, name: str) -> float:
        self.lib.drv_outputs(self.data, 0 if self.initialised else 1)
        return self.lib.drv_get(self.data, self.vr[name])

    def exit_initialization(self) -> int:
        self.initialised = True
        return self.lib.drv_exit(self.data)

    def step(self, t: float, h: float) -> int:
        return self.lib.drv_step(self.data, t, h)

    def messages(self, status: int | None = None) -> list[str]:
        lines = [ln.split("|", 1) for ln in self.lib.drv_log().decode().splitlines()]
        return [text for code, text in lines if status is None or int(code) == status]

    def state(self) -> bytes:
        return ctypes.string_at(self.data, self.lib.drv_size())

    def set_state(self, state: bytes) -> None:
        ctypes.memmove(self.data, state, len(state))
