/* MaglevLQR: optimal state feedback (LQR) of sec. III.c, native edition.
 *
 * Minimises the integral of dx' diag(Q1, Q2, Q3) dx + Ru du^2 on the linearised plant; the gain
 * comes from the continuous algebraic Riccati equation (mbss_numerics) in the output convention
 *     e = clip(e_op + K (x - x_op), e_min, e_max).
 * With the defaults (Q = diag(9, 0, 0), Ru = 1, paper matrices) K = [4095.9, 238.0, -286.9]
 * (fmu_src/MaglevLQR.py). The output has direct feedthrough from y, v, i.
 */
#include <math.h>

#include "mbss_numerics.h"
#include "mbss_controllers.h"

typedef struct {
    double y, v, i, e, Q1, Q2, Q3, Ru, y_op, i_op, e_op;
    int paper_matrices;
    double M, K, R, L, g;
    int limit_voltage;
    double e_min, e_max, K1, K2, K3;  /* K1..K3: the gains (calculated parameters) */
} MaglevLQRData;

#define MBSS_DATA MaglevLQRData
#include "MaglevLQR_vars.h"

static int design(const MaglevLQRData *d, double k[3], char *why, size_t whylen) {
    MbssControllerCommon c;
    const double Q[9] = {d->Q1, 0.0, 0.0, 0.0, d->Q2, 0.0, 0.0, 0.0, d->Q3};
    double A[9], B[3], kc[3];
    int j, status;
    MBSS_CONTROLLER_COMMON(c, d);
    if (mbss_plant_matrices(c.paper_matrices, c.y_op, c.i_op, c.e_op, &c.p, A, B, why, whylen))
        return 1;
    status = mbss_lqr(3, A, B, Q, d->Ru, "Q1,Q2,Q3", "Ru", kc, why, whylen);
    if (status != MBSS_NUM_OK) return status;
    for (j = 0; j < 3; j++) k[j] = -kc[j];  /* u = -kc x: in the u = K x convention K = -kc */
    return mbss_check_gains(k, 3, why, whylen);
}

static void set_gains(MaglevLQRData *d, const double *k) {
    d->K1 = k ? k[0] : NAN;
    d->K2 = k ? k[1] : NAN;
    d->K3 = k ? k[2] : NAN;
}

/* the design of the parameters as set; NaN gains when they admit none (reported at
   exitInitializationMode) */
static void redesign(MaglevLQRData *d) {
    double k[3];
    char why[MBSS_WHY_CHARS];
    set_gains(d, design(d, k, why, sizeof why) ? NULL : k);
}

static void reset(void *data) { redesign((MaglevLQRData *)data); }

static MbssStatus exit_initialization(void *data, MbssLogger *log) {
    MaglevLQRData *d = (MaglevLQRData *)data;
    static const char *const limits[2] = {"e_min", "e_max"};
    const double values[2] = {d->e_min, d->e_max};
    const double starts[2] = {mbss_variables[MBSS_VR_e_min].start,
                              mbss_variables[MBSS_VR_e_max].start};
    double k[3];
    char why[MBSS_WHY_CHARS];
    if (mbss_check_limits(d->e_min, d->e_max, why, sizeof why)
        || design(d, k, why, sizeof why)) {
        set_gains(d, NULL);
        mbss_log_no_design(log, why, "K1, K2, K3");
        return MBSS_ERROR;
    }
    set_gains(d, k);
    mbss_warn_unused(log, "limit_voltage", d->limit_voltage, 1, limits, values, starts, 2);
    return MBSS_OK;
}

/* e from the inputs as they are (direct feedthrough); a non-finite e is left for the glue */
static MbssStatus calculate_outputs(void *data, int in_init, MbssLogger *log) {
    MaglevLQRData *d = (MaglevLQRData *)data;
    MbssControllerCommon c;
    double k[3];
    (void)log;
    if (in_init) redesign(d);
    MBSS_CONTROLLER_COMMON(c, d);
    k[0] = d->K1;
    k[1] = d->K2;
    k[2] = d->K3;
    d->e = mbss_voltage(&c, k, d->y - d->y_op, d->v, d->i - d->i_op);
    return MBSS_OK;
}

static MbssStatus do_step(void *data, double t, double h, MbssLogger *log) {
    const MaglevLQRData *d = (const MaglevLQRData *)data;
    static const char *const names[3] = {"y", "v", "i"};
    const double values[3] = {d->y, d->v, d->i};
    (void)t;
    (void)h;
    return mbss_check_inputs(log, names, values, 3);
}

const MbssModel MBSS_MODEL = {
    "MaglevLQR", sizeof(MaglevLQRData), mbss_variables, MBSS_N_VARIABLES,
    reset, exit_initialization, calculate_outputs, do_step};
