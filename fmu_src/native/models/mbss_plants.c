/* mbss_plants.c: what the two plants share (see mbss_plants.h; fmu_src/mbss_plant_core.py). */
#include "mbss_plants.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define MAX_PHASES 64 /* contact/free switches within one communication step before holding */

int mbss_plant_check(const MbssPlantStart *s, char *why, size_t whylen) {
    const char *names[11] = {"M", "K", "R", "L", "g", "y_start", "v_start", "i_start", "y_min",
                             "e", "f_d"};
    const double values[11] = {s->M, s->K, s->R, s->L, s->g, s->y_start, s->v_start,
                               s->i_start, s->y_min, s->e, s->f_d};
    char a[40], b[40];
    int j;
    for (j = 0; j < 11; j++)
        if (mbss_require_finite(names[j], values[j], why, whylen)) return 1;
    for (j = 0; j < 5; j++) {
        if (values[j] <= 0) {
            mbss_py_repr(values[j], a, sizeof a);
            snprintf(why, whylen, "%s must be > 0, got %s", names[j], a);
            return 1;
        }
    }
    if (s->y_min <= 0) {
        mbss_py_repr(s->y_min, a, sizeof a);
        snprintf(why, whylen, "y_min must be > 0 (the magnet face), got %s", a);
        return 1;
    }
    if (s->y_start < s->y_min) {
        mbss_py_repr(s->y_min, a, sizeof a);
        mbss_py_repr(s->y_start, b, sizeof b);
        snprintf(why, whylen, "y_start must be >= y_min = %s, got %s", a, b);
        return 1;
    }
    return 0;
}

void mbss_plant_start(const MbssPlantOps *ops, const void *data, const MbssPlantStart *s,
                      double x[3], int *contact) {
    double lo, hi;
    x[0] = s->y_start;
    x[1] = s->v_start;
    x[2] = s->i_start;
    ops->release_interval(data, &lo, &hi);
    *contact = x[0] == s->y_min && !(lo <= x[2] && x[2] <= hi);
    if (*contact) {
        x[0] = s->y_min;
        x[1] = 0.0;
    }
}

double mbss_hold_current(double i0, double a, double b, double tau) {
    double i_inf;
    if (a == 0.0) return i0 + b * tau;
    i_inf = -b / a;
    return i_inf + (i0 - i_inf) * exp(a * tau);
}

/* advance i' = a i + b from i0 for at most tau_max while i stays outside [lo, hi]: the current
   when it enters (and *tau the time it took), or the current at tau_max (contact_phase) */
static double contact_phase(double i0, double a, double b, double lo, double hi, double tau_max,
                            double *tau) {
    double target, t;
    if (lo <= i0 && i0 <= hi) {
        *tau = 0.0;
        return i0;
    }
    target = i0 > hi ? hi : lo;
    if (!isfinite(target)) {
        *tau = tau_max;
        return mbss_hold_current(i0, a, b, tau_max);
    }
    if (a == 0.0) {
        t = b != 0.0 ? (target - i0) / b : INFINITY;
        if (t < 0) t = INFINITY;
    } else {
        double i_inf = -b / a;
        double ratio = i0 != i_inf ? (target - i_inf) / (i0 - i_inf) : -1.0;
        if (ratio <= 0.0) {
            t = INFINITY;
        } else {
            t = log(ratio) / a;
            if (t < 0) t = INFINITY;
        }
    }
    if (t >= tau_max) {
        *tau = tau_max;
        return mbss_hold_current(i0, a, b, tau_max);
    }
    *tau = t;
    return target;
}

double mbss_locate_contact(void (*state_after)(void *ctx, double s, double x[3]), void *ctx,
                           const double x0[3], double tau_max, double y_min, double x_hit[3]) {
    double lo = 0.0, hi = tau_max, x_mid[3];
    int k;
    memcpy(x_hit, x0, 3 * sizeof(double));
    for (k = 0; k < 80; k++) {
        double mid = 0.5 * (lo + hi);
        if (mid != 0.0) state_after(ctx, mid, x_mid);
        else memcpy(x_mid, x0, sizeof x_mid);
        if (x_mid[0] < y_min) {
            hi = mid;
        } else {
            lo = mid;
            memcpy(x_hit, x_mid, sizeof x_mid);
        }
        if (hi - lo <= 1e-15 * tau_max) break;
    }
    return lo;
}

/* the state held at the magnet face from the free-flight state x at t_hit (_reach_face) */
static void reach_face(MbssLogger *log, double y_min, double x[3], double t_hit) {
    char text[40];
    mbss_py_repr(y_min, text, sizeof text);
    mbss_log(log, MBSS_WARNING, "contact: the ball reached the magnet face y_min = %s m at t = "
             "%.9g s; it is held there while the magnet pulls harder than gravity", text, t_hit);
    x[0] = y_min;
    x[1] = 0.0;
}

typedef struct {
    const MbssPlantOps *ops;
    void *data;
    double y_min, e, t_end;
    MbssLogger *log;
    char *why;
    size_t whylen;
} StepContext;

/* one free-flight phase of at most *left seconds (ending *left before t_end) */
static MbssStatus free_phase(const StepContext *c, double x[3], double *left, int *contact) {
    double tau;
    int hit;
    if (c->ops->free_flight(c->data, x, c->e, *left, &tau, &hit, c->why, c->whylen) != MBSS_OK)
        return MBSS_ERROR;
    *left -= tau;
    if (hit) {
        reach_face(c->log, c->y_min, x, c->t_end - *left);
        *contact = 1;
    }
    return MBSS_OK;
}

/* contact and free-flight phases for the `left` seconds before t_end, at most `phases` (_phases) */
static MbssStatus phases(const StepContext *c, double x[3], int *contact, double left,
                         int phases) {
    double a, b, lo, hi, tau;
    int k;
    for (k = 0; k < phases; k++) {
        if (left <= 0.0) return MBSS_OK;
        if (*contact) {
            c->ops->contact_ode(c->data, c->e, &a, &b);
            c->ops->release_interval(c->data, &lo, &hi);
            x[2] = contact_phase(x[2], a, b, lo, hi, left, &tau);
            x[0] = c->y_min;
            x[1] = 0.0;
            left -= tau;
            *contact = left <= 0.0;
        } else if (free_phase(c, x, &left, contact) != MBSS_OK) {
            return MBSS_ERROR;
        }
    }
    if (left > 0.0) {  /* too many switches: the ball chatters at the face; hold it there */
        c->ops->contact_ode(c->data, c->e, &a, &b);
        x[0] = c->y_min;
        x[1] = 0.0;
        x[2] = mbss_hold_current(x[2], a, b, left);
        *contact = 1;
    }
    return MBSS_OK;
}

MbssStatus mbss_plant_step(const MbssPlantOps *ops, void *data, double y_min, double x[3],
                           int *contact, double e, double t, double h, MbssLogger *log) {
    char why[MBSS_WHY_CHARS];
    double xs[3], left = h;
    int c = *contact, n = MAX_PHASES;
    StepContext ctx;
    ctx.ops = ops;
    ctx.data = data;
    ctx.y_min = y_min;
    ctx.e = e;
    ctx.t_end = t + h;
    ctx.log = log;
    ctx.why = why;
    ctx.whylen = sizeof why;
    memcpy(xs, x, sizeof xs);
    why[0] = '\0';
    if (!c) {  /* the common case first: free flight, most often through the whole step */
        n = MAX_PHASES - 1;
        if (free_phase(&ctx, xs, &left, &c) != MBSS_OK) goto failed;
    }
    if (left > 0.0 && phases(&ctx, xs, &c, left, n) != MBSS_OK) goto failed;
    if (!(isfinite(xs[0]) && isfinite(xs[1]) && isfinite(xs[2]))) {
        char state[128];
        mbss_py_repr_tuple(xs, 3, state, sizeof state);
        snprintf(why, sizeof why, "the state became non-finite: %s", state);
        goto failed;
    }
    memcpy(x, xs, sizeof xs);
    *contact = c;
    return MBSS_OK;
failed:
    mbss_log(log, MBSS_ERROR, "%s", why);
    return MBSS_ERROR;
}
