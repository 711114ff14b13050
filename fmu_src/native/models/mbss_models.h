/* mbss_models.h: what the six native model files share (C99): Python's number formatting for
 * messages, Python's min/max, the finiteness checks, and the plant matrices of the designs.
 *
 * The messages of the native models are the pythonfmu editions' (the Python model files in fmu_src) word for word,
 * so numbers are written as Python's repr writes them (mbss_py_repr).
 */
#ifndef MBSS_MODELS_H
#define MBSS_MODELS_H

#include <stddef.h>
#include "mbss_model.h"

#define MBSS_WHY_CHARS 640  /* a reason: one line naming the parameter */

/* x as Python's repr(float) writes it: the shortest text that reads back as x ("0.06", "1e-05",
   "-281.6666666666671", "nan", "inf") */
void mbss_py_repr(double x, char *out, size_t size);
/* a tuple of floats as Python's repr writes it: "(0.06, 0.0, 0.8)" */
void mbss_py_repr_tuple(const double *x, int n, char *out, size_t size);

/* Python's min(a, b) and max(a, b): a unless b is smaller (larger); a NaN a passes through */
double mbss_py_min(double a, double b);
double mbss_py_max(double a, double b);

/* 0 when value is finite; else 1 with "<name> must be a finite number, got <value>" in why */
int mbss_require_finite(const char *name, double value, char *why, size_t whylen);

/* the physical parameters of eq. (9) */
typedef struct { double M, K, R, L, g; } MbssPhysical;

/* mbss_design.PhysicalParameters.validate: 0, or 1 with "<name> must be a finite positive
   number, got <value>" in why */
int mbss_validate_physical(const MbssPhysical *p, char *why, size_t whylen);

/* mbss_design.linearise: the analytic Jacobian of eq. (9) at (y_op, 0, i_op, e_op), A 3 x 3
   row-major and B 3 x 1; 0, or 1 with the reason in why (y_op not positive, p not valid) */
int mbss_linearise(double y_op, double i_op, double e_op, const MbssPhysical *p, double A[9],
                   double B[3], char *why, size_t whylen);

/* the (A, B) a controller's design or the linear plant uses: eq. (20) as printed when paper
   is true, else mbss_linearise; first y_op, i_op, e_op, M, K, R, L, g must be finite
   (ControllerModel.plant_matrices); 0, or 1 with the reason in why */
int mbss_plant_matrices(int paper, double y_op, double i_op, double e_op, const MbssPhysical *p,
                        double A[9], double B[3], char *why, size_t whylen);

/* a cache of zero-order-hold matrices by step size (plain old data: part of the FMU state) */
#define MBSS_ZOH_CACHE 4
typedef struct {
    int used, next;
    double h[MBSS_ZOH_CACHE];
    double Ad[MBSS_ZOH_CACHE][9];
    double Bd[MBSS_ZOH_CACHE][6];
} MbssZohCache;

/* [Ad Bd; 0 I] = expm([[A, B], [0, 0]] h) for the 3-state A and the 3 x m B (m = 1, 2),
   looked up in (or added to) cache unless cache is NULL (then computed afresh); 0, or non-zero with the reason */
int mbss_zoh_cached(MbssZohCache *cache, int m, const double A[9], const double *B, double h,
                    double Ad[9], double Bd[6], char *why, size_t whylen);

#endif /* MBSS_MODELS_H */
