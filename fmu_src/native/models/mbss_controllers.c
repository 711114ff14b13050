/* mbss_controllers.c: what the four controllers share (see mbss_controllers.h). */
#include "mbss_controllers.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mbss_numerics.h"

int mbss_check_limits(double e_min, double e_max, char *why, size_t whylen) {
    char a[40], b[40];
    if (isnan(e_min) || isnan(e_max)) {
        snprintf(why, whylen, "%s must be a number or +-INF, got nan",
                 isnan(e_min) ? "e_min" : "e_max");
        return 1;
    }
    if (!(e_min <= e_max)) {
        mbss_py_repr(e_min, a, sizeof a);
        mbss_py_repr(e_max, b, sizeof b);
        snprintf(why, whylen, "e_min must be <= e_max, got e_min = %s, e_max = %s", a, b);
        return 1;
    }
    return 0;
}

int mbss_check_gains(const double *gains, int n, char *why, size_t whylen) {
    char text[MBSS_WHY_CHARS / 2];
    int j;
    for (j = 0; j < n; j++) {
        if (!isfinite(gains[j])) {
            mbss_py_repr_tuple(gains, n, text, sizeof text);
            snprintf(why, whylen, "the design gives gains that are not finite (%s): the "
                     "parameters are out of range", text);
            return 1;
        }
    }
    return 0;
}

void mbss_warn_unused(MbssLogger *log, const char *name, int value, int used_when,
                      const char *const *names, const double *values, const double *starts,
                      int n) {
    char list[256];
    int j;
    if ((value != 0) == (used_when != 0)) return;
    list[0] = '\0';
    for (j = 0; j < n; j++) {
        if (values[j] != starts[j]) {
            size_t used = strlen(list);
            snprintf(list + used, sizeof list - used, "%s%s", used ? ", " : "", names[j]);
        }
    }
    if (list[0])
        mbss_log(log, MBSS_WARNING, "%s: set but not used, because %s = %s", list, name,
                 used_when ? "false" : "true");
}

void mbss_log_no_design(MbssLogger *log, const char *why, const char *calculated) {
    mbss_log(log, MBSS_ERROR, "%s; without a design the calculated parameters %s are not a "
             "number", why, calculated);
}

double mbss_clip(double e, double e_min, double e_max) {
    if (e_min <= e && e <= e_max) return e;
    return mbss_py_min(mbss_py_max(e, e_min), e_max);
}

double mbss_voltage(const MbssControllerCommon *c, const double k[3], double dy, double dv,
                    double di) {
    double e = c->e_op + k[0] * dy + k[1] * dv + k[2] * di;
    return c->limit_voltage ? mbss_clip(e, c->e_min, c->e_max) : e;
}

int mbss_place_design(const MbssControllerCommon *c, const double poles[3], const char *names,
                      double K[3], char *why, size_t whylen) {
    double A[9], B[3], k[3];
    int j, status;
    if (mbss_plant_matrices(c->paper_matrices, c->y_op, c->i_op, c->e_op, &c->p, A, B, why,
                            whylen))
        return 1;
    status = mbss_place(3, A, B, poles, names, k, why, whylen);
    if (status != MBSS_NUM_OK) return status;
    for (j = 0; j < 3; j++) K[j] = -k[j];  /* eig(A - B k) = poles: u = K x with K = -k */
    return 0;
}

MbssStatus mbss_check_inputs(MbssLogger *log, const char *const *names, const double *values,
                             int n) {
    char why[MBSS_WHY_CHARS];
    int j;
    for (j = 0; j < n; j++) {
        if (mbss_require_finite(names[j], values[j], why, sizeof why)) {
            mbss_log(log, MBSS_ERROR, "%s", why);
            return MBSS_ERROR;
        }
    }
    return MBSS_OK;
}
