/* MaglevPlant: the nonlinear magnetic ball suspension system of eq. (9), native edition.
 *
 *     y' = v,   v' = g - K i^2 / (M y^2) + f_d / M,   i' = (y / L) (e - R i)
 *
 * The voltage e and the force f_d are held over each communication step. do_step integrates the
 * held-input ODE with the embedded Dormand-Prince 5(4) pair of fmu_src/MaglevPlant.py under the
 * same error control (rtol per substep, atol 1e-15, the same step-size logic), written term by
 * term in the same order, so the same substeps are taken and the arithmetic is the same. The
 * accepted substep size is part of the FMU state. Contact with the magnet face: mbss_plants.c.
 * Bit for bit with the Python edition as long as the compiler does not fuse a * b + c into one
 * rounding (an FMA): GCC does not in ISO C mode (-std=c99); clang needs -ffp-contract=off on
 * hardware with FMA (aarch64, x86-64 built with -mfma); elsewhere the results differ by rounding.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mbss_plants.h"

typedef struct {
    double e, y, v, i;
    int contact;
    double M, K, R, L, g, y_start, v_start, i_start, y_min, rtol, f_d;
    /* internal state */
    double x[3];     /* (y, v, i) */
    int in_contact;
    double h_sub;    /* the next substep size the integrator tries [s] (0: none yet) */
    double accel_d;  /* f_d / M of the step being taken [m/s2] */
} MaglevPlantData;

#define MBSS_DATA MaglevPlantData
#include "MaglevPlant_vars.h"

#define ATOL 1e-15
#define ORDER 5
#define MAX_SUBSTEPS 200000

/* Eq. (9) with the voltage and the force held: k = (y', v', i') */
static void rhs(const MaglevPlantData *d, double y, double v, double i, double e, double k[3]) {
    k[0] = v;
    k[1] = d->g - d->K * i * i / (d->M * y * y) + d->accel_d;
    k[2] = (y / d->L) * (e - d->R * i);
}

/* one Dormand-Prince step of size h from x with first stage k1: the 5th-order solution xn, its
   derivative k7 (FSAL) and the error estimate err, the stages written out as MaglevPlant.dp45 */
static void dp45(const MaglevPlantData *d, const double x[3], const double k1[3], double h,
                 double e, double xn[3], double k7[3], double err[3]) {
    double k2[3], k3[3], k4[3], k5[3], k6[3], s[3];
    int c;
    for (c = 0; c < 3; c++) s[c] = x[c] + h * (1.0 / 5 * k1[c]);
    rhs(d, s[0], s[1], s[2], e, k2);
    for (c = 0; c < 3; c++) s[c] = x[c] + h * (3.0 / 40 * k1[c] + 9.0 / 40 * k2[c]);
    rhs(d, s[0], s[1], s[2], e, k3);
    for (c = 0; c < 3; c++)
        s[c] = x[c] + h * (44.0 / 45 * k1[c] - 56.0 / 15 * k2[c] + 32.0 / 9 * k3[c]);
    rhs(d, s[0], s[1], s[2], e, k4);
    for (c = 0; c < 3; c++)
        s[c] = x[c] + h * (19372.0 / 6561 * k1[c] - 25360.0 / 2187 * k2[c]
                           + 64448.0 / 6561 * k3[c] - 212.0 / 729 * k4[c]);
    rhs(d, s[0], s[1], s[2], e, k5);
    for (c = 0; c < 3; c++)
        s[c] = x[c] + h * (9017.0 / 3168 * k1[c] - 355.0 / 33 * k2[c] + 46732.0 / 5247 * k3[c]
                           + 49.0 / 176 * k4[c] - 5103.0 / 18656 * k5[c]);
    rhs(d, s[0], s[1], s[2], e, k6);
    /* the 5th-order weights (the k2 weight is 0): the new state */
    for (c = 0; c < 3; c++)
        xn[c] = x[c] + h * (35.0 / 384 * k1[c] + 500.0 / 1113 * k3[c] + 125.0 / 192 * k4[c]
                            - 2187.0 / 6784 * k5[c] + 11.0 / 84 * k6[c]);
    rhs(d, xn[0], xn[1], xn[2], e, k7);
    for (c = 0; c < 3; c++)
        err[c] = h * (-71.0 / 57600 * k1[c] + 71.0 / 16695 * k3[c] - 71.0 / 1920 * k4[c]
                      + 17253.0 / 339200 * k5[c] - 22.0 / 525 * k6[c] + 1.0 / 40 * k7[c]);
}

typedef struct {
    const MaglevPlantData *d;
    const double *x, *k1;
    double e;
} Bisection;

static void state_after(void *ctx, double s, double x[3]) {
    const Bisection *b = (const Bisection *)ctx;
    double k7[3], err[3];
    dp45(b->d, b->x, b->k1, s, b->e, x, k7, err);
}

/* the error norm of a substep from x to xn (max over the components, Python's max) */
static double error_norm(double rtol, const double x[3], const double xn[3],
                         const double err[3]) {
    double norm = 0.0;
    int c;
    for (c = 0; c < 3; c++) {
        double w = fabs(err[c]) / (ATOL + rtol * mbss_py_max(fabs(x[c]), fabs(xn[c])));
        norm = c ? mbss_py_max(norm, w) : w;
    }
    return isfinite(norm) ? norm : INFINITY;
}

static MbssStatus underflow(const double x[3], char *why, size_t whylen) {
    char state[128];
    mbss_py_repr_tuple(x, 3, state, sizeof state);
    snprintf(why, whylen, "integration failed: step size underflow at state %s", state);
    return MBSS_ERROR;
}

/* integrate with error control over tau_max or until y falls below y_min (free_flight) */
static MbssStatus free_flight(void *data, double x[3], double e, double tau_max, double *tau,
                              int *hit, char *why, size_t whylen) {
    MaglevPlantData *d = (MaglevPlantData *)data;
    double t = 0.0, h = d->h_sub > 0.0 ? d->h_sub : mbss_py_min(tau_max, 1e-3), k1[3];
    long n;
    *hit = 0;
    rhs(d, x[0], x[1], x[2], e, k1);
    for (n = 0; n < MAX_SUBSTEPS; n++) {
        double left = tau_max - t, hs, xn[3], k7[3], err[3], norm, factor;
        int last;
        if (left <= 0.0) {
            *tau = tau_max;
            return MBSS_OK;
        }
        last = h >= left;
        hs = last ? left : h;
        dp45(d, x, k1, hs, e, xn, k7, err);
        norm = error_norm(d->rtol, x, xn, err);
        factor = norm == 0.0 ? 5.0
                             : mbss_py_min(5.0, mbss_py_max(0.2, 0.9 * pow(norm, -1.0 / ORDER)));
        if (norm > 1.0) {
            h = hs * mbss_py_min(factor, 0.5);
            if (h < 1e-14 * mbss_py_max(1.0, fabs(tau_max))) return underflow(x, why, whylen);
            continue;
        }
        if (xn[0] < d->y_min) {
            Bisection b;
            double x_hit[3];
            b.d = d;
            b.x = x;
            b.k1 = k1;
            b.e = e;
            *tau = t + mbss_locate_contact(state_after, &b, x, hs, d->y_min, x_hit);
            memcpy(x, x_hit, sizeof x_hit);
            d->h_sub = h;
            *hit = 1;
            return MBSS_OK;
        }
        memcpy(x, xn, sizeof xn);
        memcpy(k1, k7, sizeof k7);
        t = last ? tau_max : t + hs;
        if (!last || hs >= h) h = hs * factor;
        d->h_sub = h;
    }
    snprintf(why, whylen, "integration failed: more than %d substeps in one step", MAX_SUBSTEPS);
    return MBSS_ERROR;
}

static void contact_ode(const void *data, double e, double *a, double *b) {
    const MaglevPlantData *d = (const MaglevPlantData *)data;
    *a = -d->R * d->y_min / d->L;
    *b = d->y_min * e / d->L;
}

static void release_interval(const void *data, double *lo, double *hi) {
    const MaglevPlantData *d = (const MaglevPlantData *)data;
    double weight = d->M * d->g + d->f_d;  /* net downward force at zero current [N] */
    double i_release;
    if (weight <= 0.0) {  /* pushed onto the face even without current: never released */
        *lo = INFINITY;
        *hi = -INFINITY;
        return;
    }
    i_release = d->y_min * sqrt(weight / d->K);
    *lo = -i_release;
    *hi = i_release;
}

static const MbssPlantOps OPS = {free_flight, contact_ode, release_interval};

static MbssPlantStart start_of(const MaglevPlantData *d) {
    MbssPlantStart s;
    s.M = d->M; s.K = d->K; s.R = d->R; s.L = d->L; s.g = d->g;
    s.y_start = d->y_start; s.v_start = d->v_start; s.i_start = d->i_start;
    s.y_min = d->y_min; s.e = d->e; s.f_d = d->f_d;
    return s;
}

static void reset(void *data) {
    MaglevPlantData *d = (MaglevPlantData *)data;
    d->x[0] = d->y_start;
    d->x[1] = d->v_start;
    d->x[2] = d->i_start;
    d->in_contact = 0;
    d->h_sub = 0.0;
    d->accel_d = 0.0;
}

static MbssStatus exit_initialization(void *data, MbssLogger *log) {
    MaglevPlantData *d = (MaglevPlantData *)data;
    MbssPlantStart s = start_of(d);
    char why[MBSS_WHY_CHARS];
    if (mbss_plant_check(&s, why, sizeof why)
        || mbss_require_finite("rtol", d->rtol, why, sizeof why)) {
        mbss_log(log, MBSS_ERROR, "%s", why);
        return MBSS_ERROR;
    }
    if (!(1e-15 <= d->rtol && d->rtol <= 1e-3)) {
        char text[40];
        mbss_py_repr(d->rtol, text, sizeof text);
        mbss_log(log, MBSS_ERROR, "rtol must be within [1e-15, 1e-3], got %s", text);
        return MBSS_ERROR;
    }
    d->h_sub = 0.0;
    mbss_plant_start(&OPS, d, &s, d->x, &d->in_contact);
    return MBSS_OK;
}

/* a plant has no direct feedthrough; before initialisation ends the outputs are the start
   values as set (a non-finite one is left for the glue to report) */
static MbssStatus calculate_outputs(void *data, int in_init, MbssLogger *log) {
    MaglevPlantData *d = (MaglevPlantData *)data;
    (void)log;
    d->y = in_init ? d->y_start : d->x[0];
    d->v = in_init ? d->v_start : d->x[1];
    d->i = in_init ? d->i_start : d->x[2];
    d->contact = d->in_contact;
    return MBSS_OK;
}

static MbssStatus do_step(void *data, double t, double h, MbssLogger *log) {
    MaglevPlantData *d = (MaglevPlantData *)data;
    char why[MBSS_WHY_CHARS];
    if (!isfinite(d->e)) {
        mbss_py_repr(d->e, why, sizeof why);
        mbss_log(log, MBSS_ERROR, "e must be a finite voltage, got %s", why);
        return MBSS_ERROR;
    }
    if (mbss_require_finite("f_d", d->f_d, why, sizeof why)) {
        mbss_log(log, MBSS_ERROR, "%s", why);
        return MBSS_ERROR;
    }
    d->accel_d = d->f_d / d->M;
    return mbss_plant_step(&OPS, d, d->y_min, d->x, &d->in_contact, d->e, t, h, log);
}

const MbssModel MBSS_MODEL = {
    "MaglevPlant", sizeof(MaglevPlantData), mbss_variables, MBSS_N_VARIABLES,
    reset, exit_initialization, calculate_outputs, do_step};
