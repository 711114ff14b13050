/* MaglevStateFeedback: pole-placement state feedback of sec. III.a, native edition.
 *
 *     e = clip(e_op + K1 (y - y_op) + K2 v + K3 (i - i_op), e_min, e_max),  eig(A + B K) = p1..p3
 *
 * The output has direct feedthrough from y, v, i. The gains are designed (Ackermann,
 * mbss_numerics) when initialisation ends; with the defaults they are the paper's eq. (30)
 * recomputed: K = [4268.07, 242.60, -281.67] (fmu_src/MaglevStateFeedback.py).
 */
#include <math.h>

#include "mbss_controllers.h"

typedef struct {
    double y, v, i, e, p1, p2, p3, y_op, i_op, e_op;
    int paper_matrices;
    double M, K, R, L, g;
    int limit_voltage;
    double e_min, e_max, K1, K2, K3;  /* K1..K3: the gains (calculated parameters) */
} MaglevStateFeedbackData;

#define MBSS_DATA MaglevStateFeedbackData
#include "MaglevStateFeedback_vars.h"

static int design(const MaglevStateFeedbackData *d, double k[3], char *why, size_t whylen) {
    MbssControllerCommon c;
    const double poles[3] = {d->p1, d->p2, d->p3};
    MBSS_CONTROLLER_COMMON(c, d);
    return mbss_place_design(&c, poles, "p1,p2,p3", k, why, whylen)
           || mbss_check_gains(k, 3, why, whylen);
}

static void set_gains(MaglevStateFeedbackData *d, const double *k) {
    d->K1 = k ? k[0] : NAN;
    d->K2 = k ? k[1] : NAN;
    d->K3 = k ? k[2] : NAN;
}

/* the design of the parameters as set; NaN gains when they admit none (reported at
   exitInitializationMode) */
static void redesign(MaglevStateFeedbackData *d) {
    double k[3];
    char why[MBSS_WHY_CHARS];
    set_gains(d, design(d, k, why, sizeof why) ? NULL : k);
}

static void reset(void *data) { redesign((MaglevStateFeedbackData *)data); }

static MbssStatus exit_initialization(void *data, MbssLogger *log) {
    MaglevStateFeedbackData *d = (MaglevStateFeedbackData *)data;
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
    MaglevStateFeedbackData *d = (MaglevStateFeedbackData *)data;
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
    const MaglevStateFeedbackData *d = (const MaglevStateFeedbackData *)data;
    static const char *const names[3] = {"y", "v", "i"};
    const double values[3] = {d->y, d->v, d->i};
    (void)t;
    (void)h;
    return mbss_check_inputs(log, names, values, 3);
}

const MbssModel MBSS_MODEL = {
    "MaglevStateFeedback", sizeof(MaglevStateFeedbackData), mbss_variables, MBSS_N_VARIABLES,
    reset, exit_initialization, calculate_outputs, do_step};
