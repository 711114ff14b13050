/* MaglevServoController: state feedback with integral action on the gap error, native edition.
 *
 *     z' = y - y_ref,   x_r = (y_ref, 0, i_r),   i_r = y_ref sqrt(M g / K),   e_r = R i_r
 *     e  = e_r + K1 (y - y_ref) + K2 v + K3 (i - i_r) + Kz z,   clipped to [e_min, e_max]
 *
 * The gains come from LQR (use_lqr, Q = diag(Q1, Q2, Q3, Qz), Ru) or pole placement (p1..p4) on
 * the plant augmented with the integrator, linearised at the equilibrium of y_ref when
 * initialisation ends (or at y_op, i_op, e_op when consistent_operating_point = false). The
 * integral is advanced exactly over a held step, z += h (y - y_ref), and stops while the
 * clipped output is saturated in the direction the gap error drives it (anti_windup).
 * The behaviour of fmu_src/MaglevServoController.py.
 */
#include <math.h>
#include <stdio.h>

#include "mbss_controllers.h"
#include "mbss_numerics.h"

typedef struct {
    double y, v, i, y_ref, e;
    int use_lqr;
    double Q1, Q2, Q3, Qz, Ru, p1, p2, p3, p4;
    int consistent_operating_point;
    double y_op, i_op, e_op, M, K, R, L, g;
    int limit_voltage;
    double e_min, e_max;
    int anti_windup;
    double K1, K2, K3, Kz;  /* the gains (calculated parameters) */
    /* internal state */
    double z;  /* the integral of y - y_ref [m.s] */
} MaglevServoControllerData;

#define MBSS_DATA MaglevServoControllerData
#include "MaglevServoController_vars.h"

/* the operating point of the design: the equilibrium of y_ref, or (y_op, i_op, e_op) */
static int operating_point(const MaglevServoControllerData *d, const MbssPhysical *p,
                           double op[3], char *why, size_t whylen) {
    static const char *const names[3] = {"y_op", "i_op", "e_op"};
    char text[40];
    int j;
    if (!d->consistent_operating_point) {
        op[0] = d->y_op;
        op[1] = d->i_op;
        op[2] = d->e_op;
        for (j = 0; j < 3; j++)
            if (mbss_require_finite(names[j], op[j], why, whylen)) return 1;
        return 0;
    }
    mbss_py_repr(d->y_ref, text, sizeof text);
    if (!isfinite(d->y_ref)) {
        snprintf(why, whylen, "y_ref must be finite, got %s", text);
        return 1;
    }
    if (d->y_ref <= 0) {
        snprintf(why, whylen, "y_ref must be positive (the gap to the magnet), got %s", text);
        return 1;
    }
    if (mbss_validate_physical(p, why, whylen)) return 1;
    op[0] = d->y_ref;
    op[1] = d->y_ref * sqrt(p->M * p->g / p->K);
    op[2] = p->R * op[1];
    return 0;
}

/* the gain [K1, K2, K3, Kz] (u = K [dx, z]) of the parameters as set (design, servo_gain) */
static int design(const MaglevServoControllerData *d, double k[4], char *why, size_t whylen) {
    static const char *const names[5] = {"M", "K", "R", "L", "g"};
    const MbssPhysical p = {d->M, d->K, d->R, d->L, d->g};
    const double values[5] = {d->M, d->K, d->R, d->L, d->g};
    double op[3], A[9], B[3], Aa[16] = {0.0}, Ba[4] = {0.0}, kc[4];
    int j, r, status;
    for (j = 0; j < 5; j++)
        if (mbss_require_finite(names[j], values[j], why, whylen)) return 1;
    if (mbss_validate_physical(&p, why, whylen) || operating_point(d, &p, op, why, whylen)
        || mbss_linearise(op[0], op[1], op[2], &p, A, B, why, whylen))
        return 1;
    for (r = 0; r < 3; r++) {  /* [dx, z]' = [[A, 0], [C, 0]] [dx, z] + [B; 0] du */
        for (j = 0; j < 3; j++) Aa[4 * r + j] = A[3 * r + j];
        Ba[r] = B[r];
    }
    Aa[12] = 1.0;  /* z' = C dx = dy */
    if (d->use_lqr) {
        const double Q[16] = {d->Q1, 0, 0, 0, 0, d->Q2, 0, 0, 0, 0, d->Q3, 0, 0, 0, 0, d->Qz};
        status = mbss_lqr(4, Aa, Ba, Q, d->Ru, "Q1,Q2,Q3,Qz", "Ru", kc, why, whylen);
    } else {
        const double poles[4] = {d->p1, d->p2, d->p3, d->p4};
        status = mbss_place(4, Aa, Ba, poles, "p1,p2,p3,p4", kc, why, whylen);
    }
    if (status != MBSS_NUM_OK) return status;
    for (j = 0; j < 4; j++) k[j] = -kc[j];  /* eig(Aa - Ba kc): u = K x with K = -kc */
    return mbss_check_gains(k, 4, why, whylen);
}

static void set_gains(MaglevServoControllerData *d, const double *k) {
    d->K1 = k ? k[0] : NAN;
    d->K2 = k ? k[1] : NAN;
    d->K3 = k ? k[2] : NAN;
    d->Kz = k ? k[3] : NAN;
}

static void redesign(MaglevServoControllerData *d) {
    double k[4];
    char why[MBSS_WHY_CHARS];
    set_gains(d, design(d, k, why, sizeof why) ? NULL : k);
}

static void reset(void *data) {
    MaglevServoControllerData *d = (MaglevServoControllerData *)data;
    redesign(d);
    d->z = 0.0;
}

/* the limits are checked only when they are used: finite, e_min < e_max */
static int check_limits(const MaglevServoControllerData *d, char *why, size_t whylen) {
    char a[40], b[40];
    if (!d->limit_voltage) return 0;
    if (mbss_require_finite("e_min", d->e_min, why, whylen)
        || mbss_require_finite("e_max", d->e_max, why, whylen))
        return 1;
    if (!(d->e_min < d->e_max)) {
        mbss_py_repr(d->e_min, a, sizeof a);
        mbss_py_repr(d->e_max, b, sizeof b);
        snprintf(why, whylen, "e_min must be < e_max, got e_min = %s, e_max = %s", a, b);
        return 1;
    }
    return 0;
}

static MbssStatus exit_initialization(void *data, MbssLogger *log) {
    MaglevServoControllerData *d = (MaglevServoControllerData *)data;
    static const char *const limits[2] = {"e_min", "e_max"};
    const double values[2] = {d->e_min, d->e_max};
    const double starts[2] = {mbss_variables[MBSS_VR_e_min].start,
                              mbss_variables[MBSS_VR_e_max].start};
    double k[4];
    char why[MBSS_WHY_CHARS];
    if (check_limits(d, why, sizeof why) || design(d, k, why, sizeof why)) {
        set_gains(d, NULL);
        mbss_log_no_design(log, why, "K1, K2, K3, Kz");
        return MBSS_ERROR;
    }
    set_gains(d, k);
    mbss_warn_unused(log, "limit_voltage", d->limit_voltage, 1, limits, values, starts, 2);
    d->z = 0.0;
    return MBSS_OK;
}

/* the voltage before the limits, from the inputs as set and the integral (unclipped); NaN when
   the parameters give no equilibrium (K = 0, M g / K < 0) */
static double unclipped(const MaglevServoControllerData *d) {
    double ratio = d->K != 0.0 ? d->M * d->g / d->K : NAN;
    double sq = ratio >= 0 ? sqrt(ratio) : NAN;
    double i_r = d->y_ref * sq;
    return d->R * i_r + d->K1 * (d->y - d->y_ref) + d->K2 * d->v + d->K3 * (d->i - i_r)
           + d->Kz * d->z;
}

static MbssStatus calculate_outputs(void *data, int in_init, MbssLogger *log) {
    MaglevServoControllerData *d = (MaglevServoControllerData *)data;
    double e;
    (void)log;
    if (in_init) redesign(d);
    e = unclipped(d);
    if (d->limit_voltage) e = mbss_py_min(mbss_py_max(e, d->e_min), d->e_max);
    d->e = e;
    return MBSS_OK;
}

static MbssStatus do_step(void *data, double t, double h, MbssLogger *log) {
    MaglevServoControllerData *d = (MaglevServoControllerData *)data;
    static const char *const names[4] = {"y", "v", "i", "y_ref"};
    const double values[4] = {d->y, d->v, d->i, d->y_ref};
    double error;
    (void)t;
    if (mbss_check_inputs(log, names, values, 4) != MBSS_OK) return MBSS_ERROR;
    error = d->y - d->y_ref;
    if (d->limit_voltage && d->anti_windup) {
        /* integrating would push a saturated output further into its limit: hold z */
        double e = unclipped(d);
        if ((e > d->e_max && d->Kz * error > 0) || (e < d->e_min && d->Kz * error < 0))
            return MBSS_OK;
    }
    d->z = d->z + h * error;
    return MBSS_OK;
}

const MbssModel MBSS_MODEL = {
    "MaglevServoController", sizeof(MaglevServoControllerData), mbss_variables,
    MBSS_N_VARIABLES, reset, exit_initialization, calculate_outputs, do_step};
