/* mbss_access.c: get/set by the variable table and the FMU state, shared by the FMI 2.0 and
 * FMI 3.0 glue (see mbss_glue.h). C99 and the C library only.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mbss_glue.h"

#define TEXT_CHARS 2048

/* ---- get/set ------------------------------------------------------------------------------ */

static const char *type_name(const MbssInstance *inst, MbssType type) {
    if (type == MBSS_BOOLEAN) return "Boolean";
    return inst->log.fmi == 2 ? "Real" : "Float64";
}

static const char *causality_name(MbssCausality c) {
    switch (c) {
    case MBSS_PARAMETER: return "parameter";
    case MBSS_CALCULATED: return "calculatedParameter";
    case MBSS_INPUT: return "input";
    default: return "output";
    }
}

/* the variable `vr` of `type`, or NULL with the reason logged (the error state entered) */
static const MbssVariable *variable(MbssInstance *inst, const char *call, unsigned int vr,
                                    MbssType type) {
    char text[TEXT_CHARS];
    const MbssModel *m = inst->model;
    if (vr >= m->n_variables) {
        snprintf(text, sizeof text, "%s: value reference %u: no such variable; expected "
                 "0..%u", call, vr, (unsigned)(m->n_variables - (inst->log.fmi == 2)));
        mbss_fail(inst, text);
        return NULL;
    }
    if (m->variables[vr].type != type) {
        snprintf(text, sizeof text, "%s: value reference %u: %s is a %s variable, not a %s",
                 call, vr, m->variables[vr].name, type_name(inst, m->variables[vr].type),
                 type_name(inst, type));
        mbss_fail(inst, text);
        return NULL;
    }
    return &m->variables[vr];
}

static double *real_field(MbssInstance *inst, const MbssVariable *v) {
    return (double *)(void *)((char *)inst->data + v->offset);
}

static int *boolean_field(MbssInstance *inst, const MbssVariable *v) {
    return (int *)(void *)((char *)inst->data + v->offset);
}

/* bring the outputs up to date before reading an output or a calculated parameter; a model
   that cannot (MBSS_ERROR, its reason logged) puts the instance in the error state */
static MbssStatus fresh_outputs(MbssInstance *inst, const char *call, const MbssVariable *v) {
    MbssStatus status;
    if (!inst->g.outputs_stale || v->causality == MBSS_PARAMETER || v->causality == MBSS_INPUT)
        return MBSS_OK;
    inst->g.outputs_stale = 0;
    status = inst->model->calculate_outputs(inst->data, !inst->g.initialised, &inst->log);
    if (status == MBSS_ERROR && !inst->g.failure[0])
        snprintf(inst->g.failure, sizeof inst->g.failure, "%s: the outputs could not be "
                 "computed (the message before says why)", call);
    return status;
}

/* an output never reads a non-finite number: 0.0, the reason logged once per output */
static MbssStatus finite_output(MbssInstance *inst, const MbssVariable *v, double *value) {
    char text[TEXT_CHARS], shown[32];
    if (v->causality != MBSS_OUTPUT || isfinite(*value)) return MBSS_OK;
    if (!inst->g.bad_output[v->vr]) {
        inst->g.bad_output[v->vr] = 1;
        mbss_repr(*value, shown, sizeof shown);
        snprintf(text, sizeof text, "%s: the output is not a finite number (%s) with the "
                 "parameters and inputs as set%s%s%s; it reads 0.0", v->name, shown,
                 inst->g.failure[0] ? " (the error state since " : "", inst->g.failure,
                 inst->g.failure[0] ? ")" : "");
        mbss_fail(inst, text);
    }
    *value = 0.0;
    return MBSS_ERROR;
}

static MbssStatus worst(MbssStatus a, MbssStatus b) { return a > b ? a : b; }

MbssStatus mbss_get_real(MbssInstance *inst, const char *call, const unsigned int vr[], size_t n,
                         double value[]) {
    MbssStatus status = MBSS_OK;
    size_t k;
    for (k = 0; k < n; k++) {
        const MbssVariable *v;
        if (inst->log.fmi == 3 && vr[k] == inst->model->n_variables) {
            value[k] = inst->g.time;  /* FMI 3's `time`: the end of the last step */
            continue;
        }
        v = variable(inst, call, vr[k], MBSS_REAL);
        if (!v) { value[k] = NAN; status = MBSS_ERROR; continue; }
        status = worst(status, fresh_outputs(inst, call, v));
        value[k] = *real_field(inst, v);
        status = worst(status, finite_output(inst, v, &value[k]));
    }
    return status;
}

MbssStatus mbss_get_boolean(MbssInstance *inst, const char *call, const unsigned int vr[],
                            size_t n, int value[]) {
    MbssStatus status = MBSS_OK;
    size_t k;
    for (k = 0; k < n; k++) {
        const MbssVariable *v = variable(inst, call, vr[k], MBSS_BOOLEAN);
        if (!v) { value[k] = 0; status = MBSS_ERROR; continue; }
        status = worst(status, fresh_outputs(inst, call, v));
        value[k] = *boolean_field(inst, v) != 0;
    }
    return status;
}

/* the reason a set of `v` is refused now, or NULL */
static const char *set_refusal(MbssInstance *inst, const MbssVariable *v, int finite,
                               char *why, size_t size) {
    if (inst->g.phase == MBSS_PHASE_TERMINATED) {
        snprintf(why, size, "the instance is terminated: only %sReset and %sFreeInstance "
                 "follow", inst->fmi, inst->fmi);
    } else if (v->causality == MBSS_OUTPUT || v->causality == MBSS_CALCULATED) {
        snprintf(why, size, "%s (%s) cannot be set; only inputs and parameters can", v->name,
                 causality_name(v->causality));
        return why;
    } else if (v->causality == MBSS_PARAMETER && inst->g.initialised) {
        snprintf(why, size, "parameter is fixed after initialisation");
    } else if (v->causality == MBSS_INPUT && !finite) {
        snprintf(why, size, "an input must be a finite number");
    } else {
        return NULL;
    }
    return why;
}

static MbssStatus refuse_set(MbssInstance *inst, const char *call, const MbssVariable *v,
                             const char *why, const char *shown) {
    char text[TEXT_CHARS];
    if (strncmp(why, v->name, strlen(v->name)) == 0)
        snprintf(text, sizeof text, "%s refused: %s; value %s ignored", call, why, shown);
    else
        snprintf(text, sizeof text, "%s refused: %s: %s; value %s ignored", call, v->name, why,
                 shown);
    return mbss_fail(inst, text);
}

MbssStatus mbss_set_real(MbssInstance *inst, const char *call, const unsigned int vr[], size_t n,
                         const double value[]) {
    char why[TEXT_CHARS], shown[32];
    MbssStatus status = MBSS_OK;
    size_t k;
    for (k = 0; k < n; k++) {
        const MbssVariable *v = variable(inst, call, vr[k], MBSS_REAL);
        if (!v) { status = MBSS_ERROR; continue; }
        if (set_refusal(inst, v, isfinite(value[k]), why, sizeof why)) {
            mbss_repr(value[k], shown, sizeof shown);
            status = refuse_set(inst, call, v, why, shown);
            continue;
        }
        *real_field(inst, v) = value[k];
        inst->g.outputs_stale = 1;
    }
    return status;
}

MbssStatus mbss_set_boolean(MbssInstance *inst, const char *call, const unsigned int vr[],
                            size_t n, const int value[]) {
    char why[TEXT_CHARS];
    MbssStatus status = MBSS_OK;
    size_t k;
    for (k = 0; k < n; k++) {
        const MbssVariable *v = variable(inst, call, vr[k], MBSS_BOOLEAN);
        if (!v) { status = MBSS_ERROR; continue; }
        if (set_refusal(inst, v, 1, why, sizeof why)) {
            status = refuse_set(inst, call, v, why, value[k] ? "true" : "false");
            continue;
        }
        *boolean_field(inst, v) = value[k] != 0;
        inst->g.outputs_stale = 1;
    }
    return status;
}

MbssStatus mbss_no_such_type(MbssInstance *inst, const char *call, const unsigned int vr[],
                             size_t n) {
    char text[TEXT_CHARS];
    if (n == 0) return MBSS_OK;
    snprintf(text, sizeof text, "%s: value reference %u: %s has only Real (Float64) and "
             "Boolean variables", call, vr ? vr[0] : 0u, inst->model->identifier);
    return mbss_fail(inst, text);
}

/* ---- FMU state -------------------------------------------------------------------------- */

#define STATE_MAGIC 0x4D425353u   /* "MBSS" */
#define STATE_LAYOUT 1u

typedef struct {
    unsigned magic, layout;
    unsigned long long data_size;
    char identifier[64];
    MbssGlueState g;
} StateHeader;

static size_t state_size(const MbssInstance *inst) {
    return sizeof(StateHeader) + inst->model->data_size;
}

static void snapshot(const MbssInstance *inst, unsigned char *block) {
    StateHeader h;
    memset(&h, 0, sizeof h);
    h.magic = STATE_MAGIC;
    h.layout = STATE_LAYOUT;
    h.data_size = inst->model->data_size;
    snprintf(h.identifier, sizeof h.identifier, "%s", inst->model->identifier);
    h.g = inst->g;
    memcpy(block, &h, sizeof h);
    memcpy(block + sizeof h, inst->data, inst->model->data_size);
}

/* NULL if `block` (of `size` bytes) is a state of this FMU, else why not */
static const char *foreign(const MbssInstance *inst, const unsigned char *block, size_t size) {
    StateHeader h;
    if (!block) return "no state given (a null pointer)";
    if (size < sizeof h) return "too short to be a state of this FMU";
    memcpy(&h, block, sizeof h);
    if (h.magic != STATE_MAGIC || h.layout != STATE_LAYOUT) return "not an mbss native FMU state";
    if (strncmp(h.identifier, inst->model->identifier, sizeof h.identifier) != 0
        || h.data_size != inst->model->data_size || size != state_size(inst))
        return "a state of another FMU (or another build of it)";
    return NULL;
}

static MbssStatus state_refused(MbssInstance *inst, const char *call, const char *why) {
    char text[TEXT_CHARS];
    snprintf(text, sizeof text, "%s refused: %s; expected a state of %s", call, why,
             inst->model->identifier);
    return mbss_fail(inst, text);
}

MbssStatus mbss_get_state(MbssInstance *inst, const char *call, void **state) {
    unsigned char *block;
    if (!state) return state_refused(inst, call, "no place for the state (a null pointer)");
    block = (unsigned char *)*state;
    if (block && foreign(inst, block, state_size(inst)))
        return state_refused(inst, call, "the state to overwrite is not one of this FMU's");
    if (!block) block = (unsigned char *)malloc(state_size(inst));
    if (!block) return state_refused(inst, call, "out of memory");
    snapshot(inst, block);
    *state = block;
    return MBSS_OK;
}

MbssStatus mbss_set_state(MbssInstance *inst, const char *call, const void *state) {
    const char *why = foreign(inst, (const unsigned char *)state, state_size(inst));
    StateHeader h;
    if (why) return state_refused(inst, call, why);
    memcpy(&h, state, sizeof h);
    inst->g = h.g;
    memcpy(inst->data, (const unsigned char *)state + sizeof h, inst->model->data_size);
    inst->g.outputs_stale = 1;
    return MBSS_OK;
}

MbssStatus mbss_free_state(MbssInstance *inst, const char *call, void **state) {
    if (!state || !*state) return MBSS_OK;
    if (foreign(inst, (const unsigned char *)*state, state_size(inst)))
        return state_refused(inst, call, "not a state of this FMU");
    free(*state);
    *state = NULL;
    return MBSS_OK;
}

size_t mbss_serialized_size(const MbssInstance *inst) { return state_size(inst); }

MbssStatus mbss_serialize(MbssInstance *inst, const char *call, const void *state,
                          unsigned char *out, size_t size) {
    const char *why = foreign(inst, (const unsigned char *)state, state_size(inst));
    if (why) return state_refused(inst, call, why);
    if (!out || size < state_size(inst))
        return state_refused(inst, call, "the buffer is smaller than the serialized size");
    memcpy(out, state, state_size(inst));
    return MBSS_OK;
}

MbssStatus mbss_deserialize(MbssInstance *inst, const char *call, const unsigned char *in,
                            size_t size, void **state) {
    const char *why = foreign(inst, in, size);
    void *block;
    if (why) return state_refused(inst, call, why);
    if (!state) return state_refused(inst, call, "no place for the state (a null pointer)");
    block = *state && !foreign(inst, (const unsigned char *)*state, size) ? *state : malloc(size);
    if (!block) return state_refused(inst, call, "out of memory");
    memcpy(block, in, size);
    *state = block;
    return MBSS_OK;
}
