/* MaglevObserverController: full-order observer + state feedback of sec. III.b, native edition.
 *
 *     z' = (A + G C) z + B du - G dy,   z = x_hat - x_op,  dy = y - y_op,  du = e - e_op   (eq. 32)
 *     e  = clip(e_op + K z, e_min, e_max)
 *
 * Only the gap y is measured; the outputs depend on the estimate only (no direct feedthrough).
 * Over a communication step y and the voltage applied (after the limits) are held and the
 * estimate advanced exactly: [Fd Hd; 0 I] = expm([[A + G C, [B, -G]], [0, 0]] h), cached per
 * step size. K by pole placement at p1..p3, G by duality at q1..q3 (mbss_numerics); with the
 * defaults G = [-33.8, -605.73, 28.32] (fmu_src/MaglevObserverController.py).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mbss_controllers.h"
#include "mbss_numerics.h"

typedef struct {
    double y, e, y_hat, v_hat, i_hat, p1, p2, p3, q1, q2, q3;
    int estimate_from_operating_point;
    double y_hat_start, v_hat_start, i_hat_start, y_op, i_op, e_op;
    int paper_matrices;
    double M, K, R, L, g;
    int limit_voltage;
    double e_min, e_max, K1, K2, K3, G1, G2, G3;  /* the gains (calculated parameters) */
    /* internal state */
    double z[3];     /* the deviation estimate x_hat - x_op */
    double F[9];     /* A + G C */
    double H[6];     /* [B, -G] (3 x 2) */
    MbssZohCache zoh;
} MaglevObserverControllerData;

#define MBSS_DATA MaglevObserverControllerData
#include "MaglevObserverController_vars.h"

/* K (u = K x) and G (eq. 32) of the parameters as set, and F, H of the estimate's ODE */
static int design(MaglevObserverControllerData *d, double k[3], double g[3], char *why,
                  size_t whylen) {
    MbssControllerCommon c;
    const double p[3] = {d->p1, d->p2, d->p3}, q[3] = {d->q1, d->q2, d->q3};
    static const double C[3] = {1.0, 0.0, 0.0};
    double A[9], B[3], l[3], gains[6];
    int j, r, status;
    MBSS_CONTROLLER_COMMON(c, d);
    if (mbss_plant_matrices(c.paper_matrices, c.y_op, c.i_op, c.e_op, &c.p, A, B, why, whylen))
        return 1;
    status = mbss_place(3, A, B, p, "p1,p2,p3", k, why, whylen);
    if (status == MBSS_NUM_OK) status = mbss_observer_gain(3, A, C, q, "q1,q2,q3", l, why, whylen);
    if (status != MBSS_NUM_OK) return status;
    for (j = 0; j < 3; j++) {
        k[j] = -k[j];  /* eig(A - B k) = p: K = -k */
        g[j] = -l[j];  /* eig(A - L C) = q: G = -L */
        gains[j] = k[j];
        gains[3 + j] = g[j];
    }
    if (mbss_check_gains(gains, 6, why, whylen)) return 1;
    for (r = 0; r < 3; r++) {  /* z' = (A + G C) z + [B, -G] [du, dy] */
        for (j = 0; j < 3; j++) d->F[3 * r + j] = A[3 * r + j] + g[r] * C[j];
        d->H[2 * r] = B[r];
        d->H[2 * r + 1] = -g[r];
    }
    memset(&d->zoh, 0, sizeof d->zoh);
    return 0;
}

static void set_gains(MaglevObserverControllerData *d, const double *k, const double *g) {
    d->K1 = k ? k[0] : NAN;
    d->K2 = k ? k[1] : NAN;
    d->K3 = k ? k[2] : NAN;
    d->G1 = g ? g[0] : NAN;
    d->G2 = g ? g[1] : NAN;
    d->G3 = g ? g[2] : NAN;
}

static void redesign(MaglevObserverControllerData *d) {
    double k[3], g[3];
    char why[MBSS_WHY_CHARS];
    if (design(d, k, g, why, sizeof why)) set_gains(d, NULL, NULL);
    else set_gains(d, k, g);
}

/* z at the start: the operating point, or the start parameters (the switch) */
static void start_estimate(const MaglevObserverControllerData *d, double z[3]) {
    int op = d->estimate_from_operating_point;
    z[0] = op ? 0.0 : d->y_hat_start - d->y_op;
    z[1] = d->v_hat_start;
    z[2] = op ? 0.0 : d->i_hat_start - d->i_op;
}

static void reset(void *data) {
    MaglevObserverControllerData *d = (MaglevObserverControllerData *)data;
    redesign(d);
    start_estimate(d, d->z);
}

/* the unused-parameter warnings: e_min, e_max without the limit; the start estimates of y, i
   when the estimate starts at the operating point */
static void warn_unused(const MaglevObserverControllerData *d, MbssLogger *log, int which) {
    static const char *const limits[2] = {"e_min", "e_max"};
    static const char *const starts[2] = {"y_hat_start", "i_hat_start"};
    const double limit_values[2] = {d->e_min, d->e_max};
    const double limit_starts[2] = {mbss_variables[MBSS_VR_e_min].start,
                                    mbss_variables[MBSS_VR_e_max].start};
    const double start_values[2] = {d->y_hat_start, d->i_hat_start};
    const double start_starts[2] = {mbss_variables[MBSS_VR_y_hat_start].start,
                                    mbss_variables[MBSS_VR_i_hat_start].start};
    if (which == 0)
        mbss_warn_unused(log, "limit_voltage", d->limit_voltage, 1, limits, limit_values,
                         limit_starts, 2);
    else
        mbss_warn_unused(log, "estimate_from_operating_point", d->estimate_from_operating_point,
                         0, starts, start_values, start_starts, 2);
}

static MbssStatus exit_initialization(void *data, MbssLogger *log) {
    MaglevObserverControllerData *d = (MaglevObserverControllerData *)data;
    static const char *const names[4] = {"y_hat_start", "v_hat_start", "i_hat_start", "y"};
    const double values[4] = {d->y_hat_start, d->v_hat_start, d->i_hat_start, d->y};
    double k[3], g[3];
    char why[MBSS_WHY_CHARS];
    int j;
    if (mbss_check_limits(d->e_min, d->e_max, why, sizeof why) || design(d, k, g, why, sizeof why))
        goto failed;
    set_gains(d, k, g);
    warn_unused(d, log, 0);
    for (j = 0; j < 4; j++)
        if (mbss_require_finite(names[j], values[j], why, sizeof why)) goto failed;
    warn_unused(d, log, 1);
    start_estimate(d, d->z);
    return MBSS_OK;
failed:
    set_gains(d, NULL, NULL);
    mbss_log_no_design(log, why, "K1, K2, K3, G1, G2, G3");
    return MBSS_ERROR;
}

static MbssStatus calculate_outputs(void *data, int in_init, MbssLogger *log) {
    MaglevObserverControllerData *d = (MaglevObserverControllerData *)data;
    MbssControllerCommon c;
    double z[3], k[3];
    (void)log;
    if (in_init) {
        redesign(d);
        start_estimate(d, z);
    } else {
        memcpy(z, d->z, sizeof z);
    }
    MBSS_CONTROLLER_COMMON(c, d);
    k[0] = d->K1;
    k[1] = d->K2;
    k[2] = d->K3;
    d->y_hat = d->y_op + z[0];
    d->v_hat = z[1];
    d->i_hat = d->i_op + z[2];
    d->e = mbss_voltage(&c, k, z[0], z[1], z[2]);
    return MBSS_OK;
}

static MbssStatus step_failed(MbssLogger *log, const char *what, double value,
                              const double z[3]) {
    char a[40], b[128];
    mbss_py_repr(value, a, sizeof a);
    mbss_py_repr_tuple(z, 3, b, sizeof b);
    if (strcmp(what, "y") == 0)
        mbss_log(log, MBSS_ERROR, "y must be a finite measurement, got %s", a);
    else if (strcmp(what, "e") == 0)
        mbss_log(log, MBSS_ERROR, "e is not a finite voltage (%s) with the estimate %s", a, b);
    else
        mbss_log(log, MBSS_ERROR, "the estimate became non-finite: %s", b);
    return MBSS_ERROR;
}

static MbssStatus do_step(void *data, double t, double h, MbssLogger *log) {
    MaglevObserverControllerData *d = (MaglevObserverControllerData *)data;
    MbssControllerCommon c;
    double k[3], e, du, dy, Fd[9], Hd[6], z[3];
    char why[MBSS_WHY_CHARS];
    int r;
    (void)t;
    if (!isfinite(d->y)) return step_failed(log, "y", d->y, d->z);
    MBSS_CONTROLLER_COMMON(c, d);
    k[0] = d->K1;
    k[1] = d->K2;
    k[2] = d->K3;
    e = mbss_voltage(&c, k, d->z[0], d->z[1], d->z[2]);  /* the voltage applied over the step */
    if (!isfinite(e)) return step_failed(log, "e", e, d->z);
    if (mbss_zoh_cached(&d->zoh, 2, d->F, d->H, h, Fd, Hd, why, sizeof why) != 0) {
        mbss_log(log, MBSS_ERROR, "%s", why);
        return MBSS_ERROR;
    }
    du = e - d->e_op;
    dy = d->y - d->y_op;
    for (r = 0; r < 3; r++)
        z[r] = Fd[3 * r] * d->z[0] + Fd[3 * r + 1] * d->z[1] + Fd[3 * r + 2] * d->z[2]
               + Hd[2 * r] * du + Hd[2 * r + 1] * dy;
    if (!isfinite(z[0] + z[1] + z[2])) return step_failed(log, "z", 0.0, z);
    memcpy(d->z, z, sizeof z);
    return MBSS_OK;
}

const MbssModel MBSS_MODEL = {
    "MaglevObserverController", sizeof(MaglevObserverControllerData), mbss_variables,
    MBSS_N_VARIABLES, reset, exit_initialization, calculate_outputs, do_step};
