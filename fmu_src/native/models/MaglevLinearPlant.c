/* MaglevLinearPlant: the linearised MBSS of eq. (20) around an operating point, native edition.
 *
 *     dx' = A dx + B du + (0, f_d / M, 0),   dx = x - (y_op, 0, i_op),   du = e - e_op
 *
 * The input and the outputs are absolute values, as MaglevPlant's. Stepping is exact for a held
 * input: [Ad Bd; 0 1] = expm([[A, B], [0, 0]] h), cached per step size (mbss_numerics). With
 * paper_matrices = true A and B are eq. (20) as printed, else the analytic Jacobian of eq. (9)
 * at (y_op, 0, i_op, e_op). The force has its own hold, used only when f_d != 0. Contact at the
 * end of a step is located by bisection over exact steps (fmu_src/MaglevLinearPlant.py).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mbss_plants.h"

typedef struct {
    double e, y, v, i;
    int contact;
    double M, K, R, L, g, y_start, v_start, i_start, y_min, y_op, i_op, e_op;
    int paper_matrices;
    double f_d;
    /* internal state */
    double x[3];
    int in_contact;
    double A[9], B[3], F[3];  /* F = (0, 1 / M, 0): the force's input column */
    MbssZohCache zoh, force_zoh;
    char zoh_why[MBSS_WHY_CHARS];  /* the reason a hold could not be computed */
} MaglevLinearPlantData;

#define MBSS_DATA MaglevLinearPlantData
#include "MaglevLinearPlant_vars.h"

/* the absolute state after tau seconds from x with e held (exact); cached: through the caches
   (the bisection of a contact search computes its many step sizes afresh) */
static MbssStatus advance(MaglevLinearPlantData *d, const double x[3], double e, double tau,
                          int cached, double out[3]) {
    double Ad[9], Bd[6], Cd[6], dx[3], du = e - d->e_op, n[3];
    int r;
    if (mbss_zoh_cached(cached ? &d->zoh : NULL, 1, d->A, d->B, tau, Ad, Bd, d->zoh_why,
                        sizeof d->zoh_why) != 0)
        return MBSS_ERROR;
    dx[0] = x[0] - d->y_op;
    dx[1] = x[1];
    dx[2] = x[2] - d->i_op;
    for (r = 0; r < 3; r++)
        n[r] = Ad[3 * r] * dx[0] + Ad[3 * r + 1] * dx[1] + Ad[3 * r + 2] * dx[2] + Bd[r] * du;
    if (d->f_d != 0.0) {  /* only with a disturbance (else bit for bit the voltage's hold) */
        if (mbss_zoh_cached(cached ? &d->force_zoh : NULL, 1, d->A, d->F, tau, Ad, Cd,
                            d->zoh_why, sizeof d->zoh_why) != 0)
            return MBSS_ERROR;
        for (r = 0; r < 3; r++) n[r] = n[r] + Cd[r] * d->f_d;
    }
    out[0] = d->y_op + n[0];
    out[1] = n[1];
    out[2] = d->i_op + n[2];
    return MBSS_OK;
}

typedef struct {
    MaglevLinearPlantData *d;
    const double *x;
    double e;
    int failed;
} Bisection;

static void state_after(void *ctx, double s, double x[3]) {
    Bisection *b = (Bisection *)ctx;
    if (advance(b->d, b->x, b->e, s, 0, x) != MBSS_OK) {
        b->failed = 1;
        x[0] = x[1] = x[2] = NAN;
    }
}

static MbssStatus free_flight(void *data, double x[3], double e, double tau_max, double *tau,
                              int *hit, char *why, size_t whylen) {
    MaglevLinearPlantData *d = (MaglevLinearPlantData *)data;
    double x_end[3], x_hit[3];
    Bisection b;
    *hit = 0;
    if (advance(d, x, e, tau_max, 1, x_end) != MBSS_OK) goto failed;
    if (x_end[0] >= d->y_min || isnan(x_end[0])) {
        memcpy(x, x_end, sizeof x_end);
        *tau = tau_max;
        return MBSS_OK;
    }
    b.d = d;
    b.x = x;
    b.e = e;
    b.failed = 0;
    *tau = mbss_locate_contact(state_after, &b, x, tau_max, d->y_min, x_hit);
    if (b.failed) goto failed;
    memcpy(x, x_hit, sizeof x_hit);
    *hit = 1;
    return MBSS_OK;
failed:
    snprintf(why, whylen, "%s", d->zoh_why);
    return MBSS_ERROR;
}

static void contact_ode(const void *data, double e, double *a, double *b) {
    const MaglevLinearPlantData *d = (const MaglevLinearPlantData *)data;
    *a = d->A[8];
    *b = -*a * d->i_op + d->A[6] * (d->y_min - d->y_op) + d->B[2] * (e - d->e_op);
}

static void release_interval(const void *data, double *lo, double *hi) {
    const MaglevLinearPlantData *d = (const MaglevLinearPlantData *)data;
    double a21 = d->A[3], a23 = d->A[5], dy = d->y_min - d->y_op, free_, threshold;
    /* acceleration at the face: a21 dy + a23 (i - i_op) + f_d / M >= 0 */
    free_ = a21 * dy + d->f_d / d->M;
    if (a23 == 0.0) {
        *lo = free_ >= 0 ? -INFINITY : INFINITY;
        *hi = free_ >= 0 ? INFINITY : -INFINITY;
        return;
    }
    threshold = d->i_op - free_ / a23;
    *lo = a23 < 0 ? -INFINITY : threshold;
    *hi = a23 < 0 ? threshold : INFINITY;
}

static const MbssPlantOps OPS = {free_flight, contact_ode, release_interval};

static void reset(void *data) {
    MaglevLinearPlantData *d = (MaglevLinearPlantData *)data;
    d->x[0] = d->y_start;
    d->x[1] = d->v_start;
    d->x[2] = d->i_start;
    d->in_contact = 0;
    memset(&d->zoh, 0, sizeof d->zoh);
    memset(&d->force_zoh, 0, sizeof d->force_zoh);
}

static MbssStatus exit_initialization(void *data, MbssLogger *log) {
    MaglevLinearPlantData *d = (MaglevLinearPlantData *)data;
    MbssPlantStart s;
    MbssPhysical p;
    char why[MBSS_WHY_CHARS];
    s.M = p.M = d->M; s.K = p.K = d->K; s.R = p.R = d->R; s.L = p.L = d->L; s.g = p.g = d->g;
    s.y_start = d->y_start; s.v_start = d->v_start; s.i_start = d->i_start;
    s.y_min = d->y_min; s.e = d->e; s.f_d = d->f_d;
    if (mbss_plant_check(&s, why, sizeof why)
        || mbss_plant_matrices(d->paper_matrices, d->y_op, d->i_op, d->e_op, &p, d->A, d->B,
                               why, sizeof why)) {
        mbss_log(log, MBSS_ERROR, "%s", why);
        return MBSS_ERROR;
    }
    d->F[0] = 0.0;
    d->F[1] = 1.0 / d->M;
    d->F[2] = 0.0;
    memset(&d->zoh, 0, sizeof d->zoh);  /* the holds of the matrices now in force */
    memset(&d->force_zoh, 0, sizeof d->force_zoh);
    mbss_plant_start(&OPS, d, &s, d->x, &d->in_contact);
    return MBSS_OK;
}

static MbssStatus calculate_outputs(void *data, int in_init, MbssLogger *log) {
    MaglevLinearPlantData *d = (MaglevLinearPlantData *)data;
    (void)log;
    d->y = in_init ? d->y_start : d->x[0];
    d->v = in_init ? d->v_start : d->x[1];
    d->i = in_init ? d->i_start : d->x[2];
    d->contact = d->in_contact;
    return MBSS_OK;
}

static MbssStatus do_step(void *data, double t, double h, MbssLogger *log) {
    MaglevLinearPlantData *d = (MaglevLinearPlantData *)data;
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
    return mbss_plant_step(&OPS, d, d->y_min, d->x, &d->in_contact, d->e, t, h, log);
}

const MbssModel MBSS_MODEL = {
    "MaglevLinearPlant", sizeof(MaglevLinearPlantData), mbss_variables, MBSS_N_VARIABLES,
    reset, exit_initialization, calculate_outputs, do_step};
