/* mbss_glue.c: the co-simulation state machine, logging and instantiation shared by the FMI 2.0
 * and FMI 3.0 glue of every native mbss FMU (see mbss_glue.h). Get/set and the FMU state are in
 * mbss_access.c. C99 and the C library only.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mbss_glue.h"

#define MESSAGE_CHARS 2048
#define WHY_CHARS 1024

const char *const mbss_categories[] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"};
const size_t mbss_n_categories = sizeof(mbss_categories) / sizeof(mbss_categories[0]);
#define ALL_CATEGORIES ((1u << 5) - 1u)
#define CATEGORY_ALL 4u

/* a bounded copy that says where it cut */
static void copy_text(char *out, size_t size, const char *text) {
    size_t n = strlen(text);
    if (n >= size) {
        n = size - 4;
        memcpy(out + n, "...", 4);
    } else {
        out[n] = '\0';
    }
    memcpy(out, text, n);
}

static unsigned category_of(MbssStatus status) {
    switch (status) {
    case MBSS_WARNING: return 0u;
    case MBSS_DISCARD: return 1u;
    case MBSS_ERROR: return 2u;
    default: return CATEGORY_ALL;
    }
}

/* the message as the version's logger expects it: FMI 2 loggers take a printf format ('%' is
   written "%%"), FMI 3 messages use '#' as the escape of value references ('#' is "##") */
static void escaped(char *out, size_t size, const char *text, int fmi) {
    char special = fmi == 2 ? '%' : '#';
    size_t k = 0;
    for (; *text && k + 2 < size; text++) {
        out[k++] = *text;
        if (*text == special) out[k++] = special;
    }
    out[k] = '\0';
}

/* MBSS_FMU_STDERR=0 (false, no, off) turns the standard-error lines off */
static int stderr_enabled(void) {
    const char *v = getenv("MBSS_FMU_STDERR");
    static const char *const off[] = {"0", "false", "no", "off", "FALSE", "NO", "OFF", "False"};
    size_t k;
    if (!v) return 1;
    for (k = 0; k < sizeof off / sizeof off[0]; k++)
        if (strcmp(v, off[k]) == 0) return 0;
    return 1;
}

static unsigned long long text_hash(const char *text) {
    unsigned long long h = 1469598103934665603ull;  /* FNV-1a */
    for (; *text; text++) h = (h ^ (unsigned char)*text) * 1099511628211ull;
    return h;
}

/* An error the host's logger does not receive (FMI 3, logging off or its category off): one
   line on standard error, as the pythonfmu editions write it, once per error (a refusal for the
   error state repeats the first cause, which was written: not again; an identical message, as
   a refused input at every step, once) */
static void to_stderr(struct MbssLogger *log, MbssStatus status, const char *text) {
    MbssInstance *inst = (MbssInstance *)log->env_instance;
    unsigned long long h;
    int k;
    if (status < MBSS_ERROR || !inst || !stderr_enabled()) return;
    if (inst->g.failure[0] && strcmp(text, inst->g.failure) != 0 && strstr(text, inst->g.failure))
        return;
    h = text_hash(text);
    for (k = 0; k < inst->n_said; k++)
        if (inst->said[k] == h) return;
    if (inst->n_said == MBSS_STDERR_KEYS) return;  /* that many distinct errors: enough said */
    inst->said[inst->n_said++] = h;
    fprintf(stderr, "%s (instance '%s', FMI 3): error: %s [FMI logging is off; MBSS_FMU_STDERR=0 "
            "hides these lines]\n", inst->model->identifier, log->instance, text);
    fflush(stderr);
}

/* Send one message to the host's callback, filtered as the standard says: FMI 2: warnings and
   errors always, debug (OK) messages only with logging on; FMI 3: nothing at all with logging
   off (FMI 3.0 section 2.3.1), else the categories enabled; an FMI 3 error not sent goes to
   standard error (to_stderr). `force`: a failed instantiation. */
static void deliver(struct MbssLogger *log, MbssStatus status, const char *text, int force) {
    unsigned cat = category_of(status);
    char out[2 * MESSAGE_CHARS];
    int wanted = log->logging_on && ((log->categories >> cat) & 1u);
    if (log->fmi == 2 && status != MBSS_OK) wanted = 1;
    if (log->fmi == 3 && !wanted && !force) to_stderr(log, status, text);
    if (!log->sink || !(wanted || force)) return;
    escaped(out, sizeof out, text, log->fmi);
    log->sink(log->env, log->instance, (int)status, mbss_categories[cat], out);
}

/* what the glue does with a model's message: errors during exit_initialization and do_step are
   held (the glue logs them once, after the call that failed, as "<call>: <reason>") */
static void log_text(struct MbssLogger *log, MbssStatus status, const char *text) {
    MbssInstance *inst = (MbssInstance *)log->env_instance;
    if (status == MBSS_ERROR && inst && inst->capturing && !inst->captured[0]) {
        copy_text(inst->captured, sizeof inst->captured, text);
        return;
    }
    deliver(log, status, text, 0);
}

void mbss_log(MbssLogger *log, MbssStatus status, const char *fmt, ...) {
    char text[MESSAGE_CHARS];
    va_list args;
    if (!log) return;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    log_text(log, status, text);
}

int mbss_log_debug_on(const MbssLogger *log) {
    return log && log->logging_on && ((log->categories >> CATEGORY_ALL) & 1u);
}

void mbss_message(MbssInstance *inst, MbssStatus status, const char *fmt, ...) {
    char text[MESSAGE_CHARS];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    deliver(&inst->log, status, text, 0);
}

MbssStatus mbss_set_debug_logging(MbssInstance *inst, int on, size_t n, const char *const *cats) {
    unsigned mask = 0u;
    size_t k, j;
    if (!on || n == 0) {
        inst->log.logging_on = on;
        inst->log.categories = ALL_CATEGORIES;
        return MBSS_OK;
    }
    for (k = 0; k < n; k++) {
        for (j = 0; j < mbss_n_categories; j++)
            if (cats && cats[k] && strcmp(cats[k], mbss_categories[j]) == 0) break;
        if (j == mbss_n_categories) {
            inst->log.logging_on = 1;
            mbss_message(inst, MBSS_ERROR, "%sSetDebugLogging refused: no log category \"%s\"; "
                         "expected logStatusWarning, logStatusDiscard, logStatusError, "
                         "logStatusFatal or logAll", inst->fmi, cats && cats[k] ? cats[k] : "");
            return MBSS_ERROR;
        }
        mask |= j == CATEGORY_ALL ? ALL_CATEGORIES : 1u << j;
    }
    inst->log.logging_on = 1;
    inst->log.categories = mask;
    return MBSS_OK;
}

/* ---- instantiation ---------------------------------------------------------------------- */

static const char *table_problem(const MbssModel *m) {
    size_t k;
    if (m->n_variables > MBSS_MAX_VARIABLES) return "more variables than the glue can hold";
    for (k = 0; k < m->n_variables; k++) {
        const MbssVariable *v = &m->variables[k];
        size_t width = v->type == MBSS_REAL ? sizeof(double) : sizeof(int);
        if (v->vr != k) return "a value reference is not its index in the table";
        if (v->offset + width > m->data_size) return "a variable lies outside the data";
    }
    return NULL;
}

/* the start values of the table, then the model's own reset; the glue back to instantiated */
static void start_values(MbssInstance *inst) {
    const MbssModel *m = inst->model;
    size_t k;
    memset(inst->data, 0, m->data_size);
    for (k = 0; k < m->n_variables; k++) {
        const MbssVariable *v = &m->variables[k];
        char *field = (char *)inst->data + v->offset;
        if (v->type == MBSS_REAL) {
            double start = v->start;
            memcpy(field, &start, sizeof start);
        } else {
            int start = v->start != 0.0;
            memcpy(field, &start, sizeof start);
        }
    }
    if (m->reset) m->reset(inst->data);
    memset(&inst->g, 0, sizeof inst->g);
    inst->n_said = 0;  /* a fresh instance: its errors are new */
    inst->g.phase = MBSS_PHASE_INSTANTIATED;
    inst->g.outputs_stale = 1;
}

static int refuse_instance(struct MbssLogger *log, const char *why) {
    char text[MESSAGE_CHARS + 64];
    snprintf(text, sizeof text, "fmi%dInstantiate%s refused: %s", log->fmi,
             log->fmi == 3 ? "CoSimulation" : "", why);
    deliver(log, MBSS_ERROR, text, 1);
    return 0;
}

MbssInstance *mbss_instantiate(int fmi, const char *instance_name, const char *token,
                               const char *expected_token, MbssLogSink sink, void *env,
                               int logging_on) {
    struct MbssLogger log = {0};
    MbssInstance *inst;
    const char *problem = table_problem(&MBSS_MODEL);
    char why[WHY_CHARS];
    log.sink = sink; log.env = env; log.fmi = fmi; log.logging_on = logging_on;
    log.categories = ALL_CATEGORIES;
    log.instance = instance_name ? instance_name : "";
    if (!instance_name || strspn(instance_name, " \t\r\n") == strlen(instance_name))
        return refuse_instance(&log, "instanceName must be a non-empty string"), NULL;
    if (!token || strcmp(token, expected_token) != 0) {
        snprintf(why, sizeof why, "the %s %s is not this binary's %s (a modelDescription.xml "
                 "of another build?)", fmi == 2 ? "GUID" : "instantiationToken",
                 token ? token : "(null)", expected_token);
        return refuse_instance(&log, why), NULL;
    }
    if (problem) {
        snprintf(why, sizeof why, "%s: the variable table is broken: %s", MBSS_MODEL.identifier,
                 problem);
        return refuse_instance(&log, why), NULL;
    }
    inst = (MbssInstance *)calloc(1, sizeof *inst);
    if (inst) inst->instance_name = (char *)malloc(strlen(instance_name) + 1);
    if (inst) inst->data = calloc(1, MBSS_MODEL.data_size ? MBSS_MODEL.data_size : 1);
    if (!inst || !inst->instance_name || !inst->data) {
        if (inst) { free(inst->instance_name); free(inst->data); free(inst); }
        return refuse_instance(&log, "out of memory"), NULL;
    }
    strcpy(inst->instance_name, instance_name);
    inst->model = &MBSS_MODEL;
    inst->fmi = fmi == 2 ? "fmi2" : "fmi3";
    inst->log = log;
    inst->log.instance = inst->instance_name;
    inst->log.env_instance = inst;
    start_values(inst);
    return inst;
}

void mbss_free(MbssInstance *inst) {
    if (!inst) return;
    free(inst->data);
    free(inst->instance_name);
    free(inst);
}

/* ---- the state machine ------------------------------------------------------------------ */

static const char *phase_name(const MbssInstance *inst, int phase) {
    switch (phase) {
    case MBSS_PHASE_INSTANTIATED: return "instantiated";
    case MBSS_PHASE_INITIALIZATION: return "initialization mode";
    case MBSS_PHASE_STEP: return inst->log.fmi == 2 ? "initialized" : "step mode";
    default: return "terminated";
    }
}

static void phase_list(const MbssInstance *inst, int phases, char *out, size_t size) {
    int p;
    out[0] = '\0';
    for (p = MBSS_PHASE_INSTANTIATED; p <= MBSS_PHASE_TERMINATED; p <<= 1) {
        if (!(phases & p)) continue;
        if (out[0]) strncat(out, ", ", size - strlen(out) - 1);
        strncat(out, phase_name(inst, p), size - strlen(out) - 1);
    }
}

MbssStatus mbss_fail(MbssInstance *inst, const char *message) {
    if (!inst->g.failure[0]) copy_text(inst->g.failure, sizeof inst->g.failure, message);
    deliver(&inst->log, MBSS_ERROR, message, 0);
    return MBSS_ERROR;
}

int mbss_refused(MbssInstance *inst, const char *call, int phases, int error_state_ok) {
    char why[WHY_CHARS], allowed[160], text[MESSAGE_CHARS];
    if (inst->g.failure[0] && !error_state_ok) {
        snprintf(why, sizeof why, "the instance is in the error state since %s; %sReset (or "
                 "%sSetFMU%s with a state saved before) continues", inst->g.failure, inst->fmi,
                 inst->fmi, inst->log.fmi == 2 ? "state" : "State");
    } else if (!(inst->g.phase & phases)) {
        phase_list(inst, phases, allowed, sizeof allowed);
        snprintf(why, sizeof why, "not allowed in the state '%s' (allowed in: %s)",
                 phase_name(inst, inst->g.phase), allowed);
    } else {
        return 0;
    }
    snprintf(text, sizeof text, "%s refused: %s", call, why);
    mbss_fail(inst, text);
    return 1;
}

MbssStatus mbss_setup(MbssInstance *inst, const char *call, double start_time) {
    char text[MESSAGE_CHARS];
    if (mbss_refused(inst, call, MBSS_PHASE_INSTANTIATED, 0)) return MBSS_ERROR;
    if (!isfinite(start_time)) {
        snprintf(text, sizeof text, "%s refused: startTime must be finite", call);
        return mbss_fail(inst, text);
    }
    inst->g.start_time = start_time;
    inst->g.time = start_time;
    return MBSS_OK;
}

MbssStatus mbss_enter_initialization(MbssInstance *inst) {
    char call[48];
    snprintf(call, sizeof call, "%sEnterInitializationMode", inst->fmi);
    if (mbss_refused(inst, call, MBSS_PHASE_INSTANTIATED, 0)) return MBSS_ERROR;
    inst->g.phase = MBSS_PHASE_INITIALIZATION;
    inst->g.outputs_stale = 1;
    return MBSS_OK;
}

/* call a model function that may fail; its first error message is held and logged once, as
   "<call>: <reason>", and puts the instance in the error state */
static MbssStatus guarded(MbssInstance *inst, const char *call, MbssStatus status) {
    char text[MESSAGE_CHARS + 256];
    inst->capturing = 0;
    if (status != MBSS_ERROR && !inst->captured[0]) return status;
    snprintf(text, sizeof text, "%s: %s", call,
             inst->captured[0] ? inst->captured : "failed (the model gave no reason)");
    inst->captured[0] = '\0';
    return mbss_fail(inst, text);
}

static void capture(MbssInstance *inst) {
    inst->capturing = 1;
    inst->captured[0] = '\0';
}

MbssStatus mbss_exit_initialization(MbssInstance *inst) {
    char call[48];
    MbssStatus status;
    snprintf(call, sizeof call, "%sExitInitializationMode", inst->fmi);
    if (mbss_refused(inst, call, MBSS_PHASE_INITIALIZATION, 0)) return MBSS_ERROR;
    capture(inst);
    status = guarded(inst, call, inst->model->exit_initialization(inst->data, &inst->log));
    inst->g.initialised = 1;
    inst->g.phase = MBSS_PHASE_STEP;
    inst->g.time = inst->g.start_time;
    inst->g.outputs_stale = 1;
    return status;
}

MbssStatus mbss_terminate(MbssInstance *inst) {
    char call[32];
    snprintf(call, sizeof call, "%sTerminate", inst->fmi);
    if (mbss_refused(inst, call, MBSS_PHASE_STEP, 1)) return MBSS_ERROR;
    inst->g.phase = MBSS_PHASE_TERMINATED;
    return MBSS_OK;
}

MbssStatus mbss_reset(MbssInstance *inst) {
    start_values(inst);
    return MBSS_OK;
}

/* shortest text that reads back as the same double (Python's repr of a float) */
void mbss_repr(double x, char *out, size_t size) {
    int digits;
    if (isnan(x)) { snprintf(out, size, "nan"); return; }
    if (isinf(x)) { snprintf(out, size, x > 0 ? "inf" : "-inf"); return; }
    for (digits = 1; digits <= 17; digits++) {
        snprintf(out, size, "%.*g", digits, x);
        if (strtod(out, NULL) == x) break;
    }
    if (!strpbrk(out, ".eni")) strncat(out, ".0", size - strlen(out) - 1);
}

MbssStatus mbss_do_step(MbssInstance *inst, double t, double h) {
    char call[160], ts[32], hs[32], text[MESSAGE_CHARS];
    MbssStatus status;
    if (!inst->g.failure[0] && inst->g.phase == MBSS_PHASE_STEP && h > 0.0 && isfinite(h)
        && isfinite(t)) {
        capture(inst);
        status = inst->model->do_step(inst->data, t, h, &inst->log);
        inst->g.outputs_stale = 1;
        if (status != MBSS_ERROR && !inst->captured[0]) {
            inst->capturing = 0;
            if (status != MBSS_DISCARD) inst->g.time = t + h;
            return status;
        }
    }
    mbss_repr(t, ts, sizeof ts);
    mbss_repr(h, hs, sizeof hs);
    snprintf(call, sizeof call, "%sDoStep at t = %s s with step_size = %s s", inst->fmi, ts, hs);
    if (inst->capturing) return guarded(inst, call, MBSS_ERROR);
    if (mbss_refused(inst, call, MBSS_PHASE_STEP, 0)) return MBSS_ERROR;
    snprintf(text, sizeof text, "%s refused: %s", call, h > 0.0 && isfinite(h)
             ? "currentCommunicationPoint must be finite"
             : "step_size must be positive and finite");
    return mbss_fail(inst, text);
}
