/*
 * mbss_loop.c -- the compiled stepping loop of the mbss harness: a co-simulation master for
 * one plant-controller pair of FMI 2.0 or FMI 3.0 co-simulation FMUs, a whole run in one call.
 *
 * It makes exactly the calls of harness/loop.py (harness/CONTRACT.md, "Sampled-data semantics
 * of the harness"), in the same order and with the same arguments, so that both loops give the
 * same trace bit for bit:
 *
 *   for k = 0..N, t_k = t0 + k h (computed from k, never accumulated):
 *     gauss-seidel: get plant outputs, set controller [inputs] feed and connected inputs,
 *                   get controller outputs, set plant [inputs] feed and connected inputs;
 *     jacobi:       get plant outputs, get controller outputs, then set controller feed and
 *                   inputs, then plant feed and inputs;
 *     record row k; end on a non-finite value (row k dropped), contact or y > y_max (row k
 *     kept); at k = N stop (no step); else doStep(plant), doStep(controller) over
 *     [t_k, t_k + h]; then end if the host's logger has seen an error-status message.
 *   After row k is recorded (and before its step), end (row k kept) once the host's stop flag
 *   is set: SIGINT or SIGTERM asked to stop (harness/interrupt.py).
 *   A call whose status is above Warning ends the run, naming the side, the call, the status.
 *
 * The FMUs are called through their FMI functions (addresses the host looked up in the FMUs'
 * own loaded libraries); initialisation, the initial exchange and all messages stay with the
 * host (Python).  C99, the C library only; no FMI header is needed: the types of the FMI
 * functions are written out below (fmi2Boolean is an int, fmi3Boolean a C99 bool).
 *
 * Floating point: compile without contraction (-ffp-contract=off) and without fast-math, so
 * t0 + k h is the same double as Python's.
 */
#pragma STDC FP_CONTRACT OFF

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#ifndef MBSS_LOOP_HASH
#define MBSS_LOOP_HASH "unknown"
#endif

#define MBSS_LOOP_ABI 2

#if defined(_WIN32)
#define MBSS_EXPORT __declspec(dllexport)
#else
#define MBSS_EXPORT __attribute__((visibility("default")))
#endif

typedef unsigned int vr_t; /* fmi2ValueReference; fmi3ValueReference is a uint32_t */

/* FMI 2.0 */
typedef int (*get_real2_t)(void *, const vr_t *, size_t, double *);
typedef int (*get_bool2_t)(void *, const vr_t *, size_t, int *);
typedef int (*set_real2_t)(void *, const vr_t *, size_t, const double *);
typedef int (*do_step2_t)(void *, double, double, int);
/* FMI 3.0 */
typedef int (*get_real3_t)(void *, const vr_t *, size_t, double *, size_t);
typedef int (*get_bool3_t)(void *, const vr_t *, size_t, bool *, size_t);
typedef int (*set_real3_t)(void *, const vr_t *, size_t, const double *, size_t);
typedef int (*do_step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* What a failed call was (mbss_run.fail_call). */
enum { CALL_GET_REAL = 0, CALL_GET_BOOLEAN = 1, CALL_SET_REAL = 2, CALL_DO_STEP = 3 };

/* How the run ended (mbss_run.end). */
enum { END_OK = 0, END_NONFINITE = 1, END_CONTACT = 2, END_BOUND = 3, END_CALL = 4,
       END_LOGGED = 5, END_INTERRUPTED = 6 };

#define STATUS_WARNING 1 /* fmi2Warning = fmi3Warning */

/* One FMU as the loop drives it (mirrored by harness/cloop/__init__.py). */
typedef struct {
    void *component;
    void *get_real, *get_boolean, *set_real, *do_step;
    const vr_t *out_vrs;  /* Real outputs, read into out */
    double *out;          /* a slice of the run's shared Real buffer */
    int64_t n_out;
    const vr_t *bool_vrs; /* Boolean outputs, read into bool_out */
    void *bool_out;       /* a slice of the shared Boolean buffer (int or bool elements) */
    int64_t n_bool;
    const vr_t *in_vrs;   /* connected Real inputs, in the order of the set call */
    double *in;           /* their values, gathered from the shared buffer */
    const int64_t *in_src; /* in[j] = shared[in_src[j]] */
    int64_t n_in;
    const vr_t *feed_vrs; /* [inputs] driven on this FMU */
    const double *feed;   /* (N + 1) x n_feed, row k set at t_k */
    int64_t n_feed;
} mbss_side;

/* One run (mirrored by harness/cloop/__init__.py). */
typedef struct {
    int32_t abi;          /* MBSS_LOOP_ABI, checked */
    int32_t fmi_version;  /* 2 or 3 */
    int32_t jacobi;       /* 0: gauss-seidel */
    int32_t reserved;
    mbss_side side[2];    /* plant, controller */
    double *shared;       /* the Real outputs of both, plant first */
    int64_t n_shared;
    void *shared_bool;    /* the Boolean outputs of both, plant first */
    int64_t n_shared_bool;
    double *data;         /* (N + 1) x n_shared, row k the outputs read at t_k */
    int32_t *bdata;       /* (N + 1) x n_shared_bool, zeros when given; rows with a true value */
    double t0, h;
    int64_t n;            /* N */
    int64_t iy;           /* index of the plant's y in shared, -1: none */
    int64_t ic;           /* index of the plant's contact in shared_bool, -1: none */
    double y_max;         /* +inf: no bound */
    const volatile int32_t *log_flag; /* non-zero once an error-status message was logged */
    const volatile int32_t *stop_flag; /* non-zero once SIGINT or SIGTERM asked to stop */
    /* results */
    int64_t rows;         /* rows recorded */
    int64_t k;            /* the k at which the run ended */
    int32_t end;          /* END_* */
    int32_t fail_side;    /* END_CALL: 0 plant, 1 controller */
    int32_t fail_call;    /* END_CALL: CALL_* */
    int32_t fail_status;  /* END_CALL: the status returned */
} mbss_run;

static bool bool_at(const mbss_run *r, const void *buf, int64_t j)
{
    return r->fmi_version == 3 ? ((const bool *)buf)[j] : ((const int *)buf)[j] != 0;
}

static int get_outputs(const mbss_run *r, const mbss_side *s, int *call)
{
    int st;
    size_t n = (size_t)s->n_out, nb = (size_t)s->n_bool;
    *call = CALL_GET_REAL;
    if (r->fmi_version == 3)
        st = ((get_real3_t)s->get_real)(s->component, s->out_vrs, n, s->out, n);
    else
        st = ((get_real2_t)s->get_real)(s->component, s->out_vrs, n, s->out);
    if (st > STATUS_WARNING || nb == 0)
        return st;
    *call = CALL_GET_BOOLEAN;
    if (r->fmi_version == 3)
        return ((get_bool3_t)s->get_boolean)(s->component, s->bool_vrs, nb, (bool *)s->bool_out,
                                             nb);
    return ((get_bool2_t)s->get_boolean)(s->component, s->bool_vrs, nb, (int *)s->bool_out);
}

static int set_reals(const mbss_run *r, const mbss_side *s, const vr_t *vrs, const double *v,
                     size_t n)
{
    if (r->fmi_version == 3)
        return ((set_real3_t)s->set_real)(s->component, vrs, n, v, n);
    return ((set_real2_t)s->set_real)(s->component, vrs, n, v);
}

/* The side's [inputs] feed (row k), then its connected inputs from the shared buffer. */
static int set_inputs(const mbss_run *r, const mbss_side *s, int64_t k, int *call)
{
    int st;
    *call = CALL_SET_REAL;
    if (s->n_feed > 0) {
        st = set_reals(r, s, s->feed_vrs, s->feed + k * s->n_feed, (size_t)s->n_feed);
        if (st > STATUS_WARNING)
            return st;
    }
    if (s->n_in == 0)
        return 0;
    for (int64_t j = 0; j < s->n_in; j++)
        s->in[j] = r->shared[s->in_src[j]];
    return set_reals(r, s, s->in_vrs, s->in, (size_t)s->n_in);
}

static int do_step(const mbss_run *r, const mbss_side *s, double t)
{
    if (r->fmi_version == 3) {
        bool event = false, terminate = false, early = false;
        double last = t;
        return ((do_step3_t)s->do_step)(s->component, t, r->h, true, &event, &terminate, &early,
                                        &last);
    }
    return ((do_step2_t)s->do_step)(s->component, t, r->h, 1);
}

/* The exchange at t_k; returns the first status above Warning (0 if none) and who made it. */
static int exchange(const mbss_run *r, int64_t k, int *side, int *call)
{
    const mbss_side *p = &r->side[0], *c = &r->side[1];
    int st;
    if ((st = get_outputs(r, p, call)) > STATUS_WARNING) { *side = 0; return st; }
    if (r->jacobi) {
        if ((st = get_outputs(r, c, call)) > STATUS_WARNING) { *side = 1; return st; }
        if ((st = set_inputs(r, c, k, call)) > STATUS_WARNING) { *side = 1; return st; }
    } else {
        if ((st = set_inputs(r, c, k, call)) > STATUS_WARNING) { *side = 1; return st; }
        if ((st = get_outputs(r, c, call)) > STATUS_WARNING) { *side = 1; return st; }
    }
    if ((st = set_inputs(r, p, k, call)) > STATUS_WARNING) { *side = 0; return st; }
    return 0;
}

/* Row k into data (and bdata if a Boolean is true); the end condition it meets, or END_OK. */
static int record(mbss_run *r, int64_t k)
{
    int64_t n = r->n_shared, nb = r->n_shared_bool;
    bool any_true = false;
    memcpy(r->data + k * n, r->shared, (size_t)n * sizeof(double));
    for (int64_t j = 0; j < nb; j++)
        any_true = any_true || bool_at(r, r->shared_bool, j);
    if (any_true)
        for (int64_t j = 0; j < nb; j++)
            r->bdata[k * nb + j] = r->fmi_version == 3
                ? (int32_t)bool_at(r, r->shared_bool, j)
                : (int32_t)((const int *)r->shared_bool)[j];
    for (int64_t j = 0; j < n; j++)
        if (!isfinite(r->shared[j]))
            return END_NONFINITE;
    if (r->ic >= 0 && bool_at(r, r->shared_bool, r->ic))
        return END_CONTACT;
    if (r->iy >= 0 && r->shared[r->iy] > r->y_max)
        return END_BOUND;
    return END_OK;
}

static int fail(mbss_run *r, int64_t k, int side, int call, int status)
{
    r->k = k;
    r->end = END_CALL;
    r->fail_side = side;
    r->fail_call = call;
    r->fail_status = status;
    return END_CALL;
}

/* The whole run: returns r->end (END_*), with r->rows and r->k set. */
MBSS_EXPORT int mbss_run_loop(mbss_run *r)
{
    int side = 0, call = 0, st;
    if (r->abi != MBSS_LOOP_ABI)
        return -1;
    r->rows = 0;
    r->end = END_OK;
    for (int64_t k = 0; k <= r->n; k++) {
        double t = r->t0 + (double)k * r->h; /* from k, never accumulated */
        if ((st = exchange(r, k, &side, &call)) > STATUS_WARNING)
            return fail(r, k, side, call, st);
        int end = record(r, k);
        r->rows = k + 1;
        r->k = k;
        if (end == END_OK && *r->stop_flag)
            end = END_INTERRUPTED;
        if (end != END_OK) {
            r->end = end;
            return end;
        }
        if (k == r->n)
            break;
        for (side = 0; side < 2; side++)
            if ((st = do_step(r, &r->side[side], t)) > STATUS_WARNING)
                return fail(r, k, side, CALL_DO_STEP, st);
        if (*r->log_flag) {
            r->end = END_LOGGED;
            return END_LOGGED;
        }
    }
    return END_OK;
}

/* What the host checks before it trusts the library: the layout and the source it was built
 * from. */
MBSS_EXPORT int mbss_loop_abi(void) { return MBSS_LOOP_ABI; }
MBSS_EXPORT size_t mbss_loop_sizeof_run(void) { return sizeof(mbss_run); }
MBSS_EXPORT size_t mbss_loop_sizeof_side(void) { return sizeof(mbss_side); }
MBSS_EXPORT const char *mbss_loop_source_hash(void) { return MBSS_LOOP_HASH; }
