/* mbss_models.c: what the six native model files share (see mbss_models.h). */
#include "mbss_models.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mbss_numerics.h"

/* Eq. (20) of the paper, exactly as printed (mbss_design.PAPER_A, PAPER_B). */
static const double PAPER_A[9] = {0.0, 1.0, 0.0, 296.29, 0.0, -22.2, 0.0, 0.0, -1.2};
static const double PAPER_B[3] = {0.0, 0.0, 0.12};

/* Python's float repr: the shortest round-tripping digits, positional for exponents -4..15 */
void mbss_py_repr(double x, char *out, size_t size) {
    char buf[40], digits[24], *p;
    int d, n = 0, ex;
    size_t k;
    if (isnan(x)) { snprintf(out, size, "nan"); return; }
    if (isinf(x)) { snprintf(out, size, x > 0 ? "inf" : "-inf"); return; }
    if (x == 0.0) { snprintf(out, size, signbit(x) ? "-0.0" : "0.0"); return; }
    for (d = 1; d <= 17; d++) {
        snprintf(buf, sizeof buf, "%.*e", d - 1, x);
        if (strtod(buf, NULL) == x) break;
    }
    for (p = buf + (buf[0] == '-'); *p && *p != 'e'; p++)
        if (*p != '.') digits[n++] = *p;
    digits[n] = '\0';
    ex = atoi(p + 1);
    k = 0;
    if (buf[0] == '-' && size > 1) out[k++] = '-';
    out[k] = '\0';
    if (ex >= -4 && ex < 16) {
        char body[48];
        if (ex >= 0) {
            int j, m = 0;
            for (j = 0; j <= ex; j++) body[m++] = j < n ? digits[j] : '0';
            body[m++] = '.';
            if (n > ex + 1) for (j = ex + 1; j < n; j++) body[m++] = digits[j];
            else body[m++] = '0';
            body[m] = '\0';
        } else {
            snprintf(body, sizeof body, "0.%.*s%s", -ex - 1, "0000", digits);
        }
        snprintf(out + k, size - k, "%s", body);
    } else {
        snprintf(out + k, size - k, "%c%s%se%c%02d", digits[0], n > 1 ? "." : "",
                 digits + 1, ex < 0 ? '-' : '+', abs(ex));
    }
}

void mbss_py_repr_tuple(const double *x, int n, char *out, size_t size) {
    size_t used;
    int j;
    snprintf(out, size, "(");
    for (j = 0; j < n; j++) {
        char one[40];
        mbss_py_repr(x[j], one, sizeof one);
        used = strlen(out);
        snprintf(out + used, size - used, "%s%s", j ? ", " : "", one);
    }
    used = strlen(out);
    snprintf(out + used, size - used, n == 1 ? ",)" : ")");
}

double mbss_py_min(double a, double b) { return b < a ? b : a; }
double mbss_py_max(double a, double b) { return b > a ? b : a; }

int mbss_require_finite(const char *name, double value, char *why, size_t whylen) {
    char text[40];
    if (isfinite(value)) return 0;
    mbss_py_repr(value, text, sizeof text);
    snprintf(why, whylen, "%s must be a finite number, got %s", name, text);
    return 1;
}

int mbss_validate_physical(const MbssPhysical *p, char *why, size_t whylen) {
    const char *names[5] = {"M", "K", "R", "L", "g"};
    const double values[5] = {p->M, p->K, p->R, p->L, p->g};
    int j;
    for (j = 0; j < 5; j++) {
        if (!(isfinite(values[j]) && values[j] > 0)) {
            char text[40];
            mbss_py_repr(values[j], text, sizeof text);
            snprintf(why, whylen, "%s must be a finite positive number, got %s", names[j], text);
            return 1;
        }
    }
    return 0;
}

int mbss_linearise(double y_op, double i_op, double e_op, const MbssPhysical *p, double A[9],
                   double B[3], char *why, size_t whylen) {
    const char *names[3] = {"y_op", "i_op", "e_op"};
    const double values[3] = {y_op, i_op, e_op};
    int j;
    for (j = 0; j < 3; j++) {  /* mbss_design.require_real */
        if (!isfinite(values[j])) {
            char text[40];
            mbss_py_repr(values[j], text, sizeof text);
            snprintf(why, whylen, "%s must be finite, got %s", names[j], text);
            return 1;
        }
    }
    if (y_op <= 0) {
        char text[40];
        mbss_py_repr(y_op, text, sizeof text);
        snprintf(why, whylen, "y_op must be positive (the gap to the magnet), got %s", text);
        return 1;
    }
    if (mbss_validate_physical(p, why, whylen)) return 1;
    /* term by term as mbss_design.linearise (x**2, x**3 are Python's pow) */
    A[0] = 0.0; A[1] = 1.0; A[2] = 0.0;
    A[3] = 2 * p->K * pow(i_op, 2) / (p->M * pow(y_op, 3));
    A[4] = 0.0;
    A[5] = -2 * p->K * i_op / (p->M * pow(y_op, 2));
    A[6] = (e_op - p->R * i_op) / p->L;
    A[7] = 0.0;
    A[8] = -p->R * y_op / p->L;
    B[0] = 0.0; B[1] = 0.0; B[2] = y_op / p->L;
    return 0;
}

int mbss_plant_matrices(int paper, double y_op, double i_op, double e_op, const MbssPhysical *p,
                        double A[9], double B[3], char *why, size_t whylen) {
    const char *names[8] = {"y_op", "i_op", "e_op", "M", "K", "R", "L", "g"};
    const double values[8] = {y_op, i_op, e_op, p->M, p->K, p->R, p->L, p->g};
    int j;
    for (j = 0; j < 8; j++)
        if (mbss_require_finite(names[j], values[j], why, whylen)) return 1;
    if (!paper) return mbss_linearise(y_op, i_op, e_op, p, A, B, why, whylen);
    memcpy(A, PAPER_A, sizeof PAPER_A);
    memcpy(B, PAPER_B, sizeof PAPER_B);
    return 0;
}

int mbss_zoh_cached(MbssZohCache *cache, int m, const double A[9], const double *B, double h,
                    double Ad[9], double Bd[6], char *why, size_t whylen) {
    int j, status;
    if (cache) {
        for (j = 0; j < cache->used; j++) {
            if (cache->h[j] == h) {
                memcpy(Ad, cache->Ad[j], 9 * sizeof(double));
                memcpy(Bd, cache->Bd[j], (size_t)(3 * m) * sizeof(double));
                return MBSS_NUM_OK;
            }
        }
    }
    status = mbss_zoh(3, m, A, B, h, Ad, Bd, why, whylen);
    if (status != MBSS_NUM_OK || !cache) return status;
    j = cache->used < MBSS_ZOH_CACHE ? cache->used++ : cache->next;
    cache->next = (j + 1) % MBSS_ZOH_CACHE;
    cache->h[j] = h;
    memcpy(cache->Ad[j], Ad, 9 * sizeof(double));
    memcpy(cache->Bd[j], Bd, (size_t)(3 * m) * sizeof(double));
    return MBSS_NUM_OK;
}
