/* mbss_controllers.h: what the four controllers share (fmu_src/mbss_controller_core.py): the
 * operating point and physical parameters of the design, the voltage limits and their checks,
 * the unused-parameter warnings, the gain checks, and the output law
 *
 *     e = clip(e_op + K1 (y - y_op) + K2 v + K3 (i - i_op), e_min, e_max)
 *
 * (the paper's convention u = K x). Gains are designed when initialisation ends from the
 * parameters then in force; before that, redesigned whenever the outputs are computed, so a
 * master exchanging values in initialisation mode reads the design of the parameters as set.
 */
#ifndef MBSS_CONTROLLERS_H
#define MBSS_CONTROLLERS_H

#include "mbss_models.h"

/* the parameters every controller but the servo shares (COMMON_VARIABLES) */
typedef struct {
    double y_op, i_op, e_op;
    int paper_matrices;
    MbssPhysical p;
    int limit_voltage;
    double e_min, e_max;
} MbssControllerCommon;

/* fill an MbssControllerCommon from a model's data with the fields of COMMON_VARIABLES */
#define MBSS_CONTROLLER_COMMON(c, d) do { \
    (c).y_op = (d)->y_op; (c).i_op = (d)->i_op; (c).e_op = (d)->e_op; \
    (c).paper_matrices = (d)->paper_matrices; \
    (c).p.M = (d)->M; (c).p.K = (d)->K; (c).p.R = (d)->R; (c).p.L = (d)->L; (c).p.g = (d)->g; \
    (c).limit_voltage = (d)->limit_voltage; (c).e_min = (d)->e_min; (c).e_max = (d)->e_max; \
} while (0)

/* ControllerModel.check_limits: e_min, e_max not NaN, e_min <= e_max; 0 or 1 with why */
int mbss_check_limits(double e_min, double e_max, char *why, size_t whylen);

/* ControllerModel.designed: 0 when every gain is finite, else 1 with "the design gives gains
   that are not finite ((...)): the parameters are out of range" */
int mbss_check_gains(const double *gains, int n, char *why, size_t whylen);

/* warn_unused: when the Boolean parameter `name` is not `used_when`, a warning naming the
   parameters of `names` (n of them) whose values differ from their starts: "e_min, e_max: set
   but not used, because limit_voltage = false" */
void mbss_warn_unused(MbssLogger *log, const char *name, int value, int used_when,
                      const char *const *names, const double *values, const double *starts,
                      int n);

/* the error message of a failed initialisation: the reason and "; without a design the
   calculated parameters <names> are not a number" (ControllerModel.initialisation_failed) */
void mbss_log_no_design(MbssLogger *log, const char *why, const char *calculated);

/* e within [e_min, e_max] (ControllerModel.clip; a NaN e passes through) */
double mbss_clip(double e, double e_min, double e_max);

/* the output law for the deviations dx = (dy, dv, di) with the gains k (ControllerModel.voltage):
   e_op + k1 dy + k2 dv + k3 di, clipped when limit_voltage */
double mbss_voltage(const MbssControllerCommon *c, const double k[3], double dy, double dv,
                    double di);

/* the state-feedback design by pole placement: eig(A + B K) = poles (place_gain, u = K x) for
   the (A, B) of c; 0, or non-zero with the reason naming the parameter */
int mbss_place_design(const MbssControllerCommon *c, const double poles[3], const char *names,
                      double K[3], char *why, size_t whylen);

/* the inputs' check of a step: each of the n values finite, else MBSS_ERROR with "<name> must be
   a finite number, got <value>" logged */
MbssStatus mbss_check_inputs(MbssLogger *log, const char *const *names, const double *values,
                             int n);

#endif /* MBSS_CONTROLLERS_H */
