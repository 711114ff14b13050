/* mbss_glue.h: what fmi2_glue.c and fmi3_glue.c share (C99): the co-simulation state machine,
 * get/set by the variable table, logging through the host's callback, the FMU state.
 *
 * The FMI 2 and FMI 3 co-simulation states an mbss FMU passes through are the same
 * (instantiated, initialization mode, step mode, terminated; the FMUs have no event mode), so
 * one machine serves both; its messages name the calls with the version's prefix ("fmi2",
 * "fmi3"). A call the machine forbids in the current state, or one with a bad argument, is
 * refused: it changes nothing, logs the call, its arguments and the state with status Error and
 * returns Error. Every call that returns Error puts the instance in the error state (the FMI
 * 2.0 and 3.0 meaning of fmi2Error / fmi3Error: the simulation cannot go on with it): every
 * later doStep is refused naming its own time and the first cause, until fmi2Reset /
 * fmi3Reset or a set FMU state saved before.
 */
#ifndef MBSS_GLUE_H
#define MBSS_GLUE_H

#include <stddef.h>
#include "mbss_model.h"

#define MBSS_FAILURE_CHARS 640
#define MBSS_MAX_VARIABLES 96

typedef enum {
    MBSS_PHASE_INSTANTIATED = 1,
    MBSS_PHASE_INITIALIZATION = 2,
    MBSS_PHASE_STEP = 4,
    MBSS_PHASE_TERMINATED = 8
} MbssPhase;

/* the host's logger, as one signature for both versions (fmi2_glue.c / fmi3_glue.c adapt it) */
typedef void (*MbssLogSink)(void *env, const char *instance, int status, const char *category,
                            const char *message);

struct MbssLogger {
    MbssLogSink sink;
    void *env;
    const char *instance;
    int fmi;                   /* 2 or 3 */
    int logging_on;            /* debug logging (fmi2) / any logging (fmi3) */
    unsigned categories;       /* bit k: category k enabled (see mbss_categories) */
    void *env_instance;        /* the MbssInstance the logger belongs to */
};

/* FMI 3 with logging off: the errors written to standard error instead (remembered, so once). */
#define MBSS_STDERR_KEYS 32

/* The glue's part of the FMU state: plain old data, copied with the model's data. */
typedef struct {
    int phase;                 /* MbssPhase */
    int initialised;           /* exitInitializationMode was called */
    int outputs_stale;         /* an input, a parameter or the state changed since outputs */
    double time;               /* [s] the end of the last step (FMI 3's `time`) */
    double start_time;         /* [s] */
    char failure[MBSS_FAILURE_CHARS];           /* "": not in the error state; else its cause */
    unsigned char bad_output[MBSS_MAX_VARIABLES];  /* a non-finite value read as 0.0, logged */
} MbssGlueState;

typedef struct {
    const MbssModel *model;
    struct MbssLogger log;
    char *instance_name;
    const char *fmi;           /* "fmi2" or "fmi3": the prefix of the calls in messages */
    MbssGlueState g;
    void *data;                /* model->data_size bytes */
    int capturing;             /* in a model call whose first error message the glue holds */
    char captured[1024];       /* that message */
    unsigned long long said[MBSS_STDERR_KEYS]; /* hashes of the errors written to stderr */
    int n_said;
} MbssInstance;

/* The log categories of the model descriptions (pythonfmu's names), in bit order. */
extern const char *const mbss_categories[];
extern const size_t mbss_n_categories;

MbssInstance *mbss_instantiate(int fmi, const char *instance_name, const char *token,
                               const char *expected_token, MbssLogSink sink, void *env,
                               int logging_on);
void mbss_free(MbssInstance *inst);
MbssStatus mbss_set_debug_logging(MbssInstance *inst, int on, size_t n, const char *const *cats);
void mbss_message(MbssInstance *inst, MbssStatus status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* shortest text that reads back as the same double (as Python's repr of a float) */
void mbss_repr(double x, char *out, size_t size);

/* the state machine; `call` is the call with its arguments, as logged */
MbssStatus mbss_setup(MbssInstance *inst, const char *call, double start_time);
MbssStatus mbss_enter_initialization(MbssInstance *inst);
MbssStatus mbss_exit_initialization(MbssInstance *inst);
MbssStatus mbss_terminate(MbssInstance *inst);
MbssStatus mbss_reset(MbssInstance *inst);
MbssStatus mbss_do_step(MbssInstance *inst, double t, double h);
/* 1 (and the call refused, logged) unless the phase is one of `phases` (a mask) and, unless
   error_state_ok, the instance is not in the error state */
int mbss_refused(MbssInstance *inst, const char *call, int phases, int error_state_ok);
/* enter the error state with `message` (logged with status Error); returns MBSS_ERROR */
MbssStatus mbss_fail(MbssInstance *inst, const char *message);

/* get/set by value reference; `call` is the FMI function's name; the FMI 3 `time` (value
   reference n_variables) is read by mbss_get_real */
MbssStatus mbss_get_real(MbssInstance *inst, const char *call, const unsigned int vr[], size_t n,
                         double value[]);
MbssStatus mbss_get_boolean(MbssInstance *inst, const char *call, const unsigned int vr[],
                            size_t n, int value[]);
MbssStatus mbss_set_real(MbssInstance *inst, const char *call, const unsigned int vr[], size_t n,
                         const double value[]);
MbssStatus mbss_set_boolean(MbssInstance *inst, const char *call, const unsigned int vr[],
                            size_t n, const int value[]);
/* a variable of a type the FMUs do not have: refused, naming the references */
MbssStatus mbss_no_such_type(MbssInstance *inst, const char *call, const unsigned int vr[],
                             size_t n);

/* FMU state: a heap copy of the glue state and the model's data (one block) */
MbssStatus mbss_get_state(MbssInstance *inst, const char *call, void **state);
MbssStatus mbss_set_state(MbssInstance *inst, const char *call, const void *state);
MbssStatus mbss_free_state(MbssInstance *inst, const char *call, void **state);
size_t mbss_serialized_size(const MbssInstance *inst);
MbssStatus mbss_serialize(MbssInstance *inst, const char *call, const void *state,
                          unsigned char *out, size_t size);
MbssStatus mbss_deserialize(MbssInstance *inst, const char *call, const unsigned char *in,
                            size_t size, void **state);

#endif /* MBSS_GLUE_H */
