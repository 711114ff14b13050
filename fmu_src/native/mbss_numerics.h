/* mbss_numerics.h - the numerical core of the native mbss FMUs (C99, libc and libm only).
 *
 * Matrix exponential and zero-order hold, single-input pole placement (Ackermann), the observer
 * gain by duality, the continuous-time LQR gain (algebraic Riccati equation), and the small
 * dense kernels they rest on.  The native twin of fmu_src/mbss_design.py and fmu_src/mbss_lqr.py:
 * the same refusals with the same messages, the same results to near rounding.
 *
 * Conventions (those of control textbooks, not of the Python designs' u = K x):
 *   mbss_place:         eig(A - B K) = poles          (the Python place_gain returns -K)
 *   mbss_observer_gain: eig(A - L C) = poles          (the Python observer_gain returns -L)
 *   mbss_lqr:           u = -K x, K = R^-1 B' P       (the Python lqr_gain returns -K)
 * All matrices are dense, row-major, n <= MBSS_NUM_MAXN; vectors (B, C, K, L) have n entries.
 * Every function returns MBSS_NUM_OK or one of the non-zero codes below, and on failure writes
 * a one-line reason into why[whylen] (if why is not NULL and whylen > 0) that leads with the
 * parameter(s) at fault, e.g. "p1, p2, p3: (A, B) is not controllable (rank 2 < 3); check the
 * operating point and physical parameters" (the Python designs' words, numbers written as
 * Python's repr writes them).  Outputs are written only on success.  No function allocates,
 * keeps state or is unsafe to call from several threads at once; the stack use is at most
 * 66 KiB (mbss_solve at n = nrhs = 64), 47 KiB for mbss_lqr, 13 KiB for the others.
 * Where the native edition is stricter than the Python one, by design:
 *   - an expm or ZOH whose result overflows is refused (numpy returns inf or nan);
 *   - an LQR whose Hamiltonian has eigenvalues on the imaginary axis is refused, e.g. the servo's
 *     Qz = 0 (the integrator's pole 0 is unobservable in Q); scipy may return, by rounding, a
 *     gain whose closed loop keeps a pole at |s| < 1e-12 there, which the Python edition accepts.
 * and more capable: an LQR that scipy's solver fails on numerically (a weak magnet with
 * Q / R ~ 1e-11, where the Python edition refuses) is designed (residual 1e-16).
 * Arithmetic: results are reproducible bit for bit for one build; across compilers they agree to
 * rounding (compile with -ffp-contract=off where the compiler would otherwise fuse a*b+c).
 */
#ifndef MBSS_NUMERICS_H
#define MBSS_NUMERICS_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MBSS_NUM_MAXN 8 /* largest state dimension n (mbss_zoh: n + m <= MBSS_NUM_MAXN + 2) */

#define MBSS_NUM_OK 0
#define MBSS_NUM_EARG 1           /* n, m out of range, a NULL pointer, bad names */
#define MBSS_NUM_ENONFINITE 2     /* a NaN or infinity in an argument, or a result overflowed */
#define MBSS_NUM_EUNCONTROLLABLE 3 /* (A, B) not controllable, (A, C) not observable */
#define MBSS_NUM_EREPEATED 4      /* a pole repeated more often than rank(B) */
#define MBSS_NUM_EWEIGHT 5        /* Q not symmetric or not positive semi-definite, R <= 0 */
#define MBSS_NUM_ENOSOLUTION 6    /* no stabilising Riccati solution, closed loop unstable */
#define MBSS_NUM_ESINGULAR 7      /* a linear system that is singular to working precision */
#define MBSS_NUM_ENOCONV 8        /* an iteration that did not converge */

/* expA = exp(A), A n x n (n <= MBSS_NUM_MAXN + 2): scaling and squaring with a Pade approximant
 * of degree 3..13 chosen by ||A||_1 (Higham 2005), the arithmetic of mbss_design.expm */
int mbss_expm(int n, const double *A, double *expA, char *why, size_t whylen);

/* zero-order hold: [Ad Bd; 0 I] = expm([[A, B], [0, 0]] h), B is n x m (m <= 2) */
int mbss_zoh(int n, int m, const double *A, const double *B, double h,
             double *Ad, double *Bd, char *why, size_t whylen);

/* single-input pole placement, Ackermann: K (1 x n) such that eig(A - B K) = poles (n real
 * poles; names like "p1,p2,p3" used in messages, NULL for "p1,...,pn"); refuses non-finite
 * poles, a pole repeated more often than rank(B) = 1, an uncontrollable pair, like
 * mbss_design.place_gain (in its order: poles, controllability, repeats) */
int mbss_place(int n, const double *A, const double *B, const double *poles,
               const char *names, double *K, char *why, size_t whylen);

/* observer gain by duality: L (n x 1) such that eig(A - L C) = poles, C is 1 x n (names NULL:
 * "q1,...,qn"); "(A, C) is not observable" where mbss_place says "not controllable" */
int mbss_observer_gain(int n, const double *A, const double *C, const double *poles,
                       const char *names, double *L, char *why, size_t whylen);

/* continuous LQR, one input: K = R^-1 B' P with A'P + PA - PB R^-1 B'P + Q = 0 (u = -K x);
 * refusals as mbss_lqr.lqr_gain, in its order: Q non-finite, R non-finite or <= 0, Q not
 * symmetric (numpy.allclose), not PSD (with its eigenvalues), (A, B) not controllable (as the
 * Python edition: stricter than stabilisable), no stabilising solution, closed loop not stable;
 * q_names e.g. "Q1,Q2,Q3" (NULL: "Q1,...,Qn"), r_name "Ru" (NULL: "Ru").  Method: the stable
 * invariant subspace of the Hamiltonian by the matrix sign function (Q and R first scaled alike
 * to balance its blocks), then Newton-Kleinman steps in defect-correction form (a Lyapunov
 * solve each) while the residual falls; if that leaves a residual above 1e-8 or a loop that is
 * not stable, Newton-Kleinman from a stabilising gain (Ackermann, the open-loop eigenvalues
 * reflected into the left half-plane); refused (MBSS_NUM_ENOCONV) if the relative CARE
 * residual (see mbss_lqr_care) is still above 1e-8.  Q is used symmetrised, (Q + Q') / 2. */
int mbss_lqr(int n, const double *A, const double *B, const double *Q, double R,
             const char *q_names, const char *r_name, double *K, char *why, size_t whylen);

/* mbss_lqr that also returns the stabilising Riccati solution P (n x n, symmetric; P may be
 * NULL) and the relative residual it reached (res may be NULL):
 * ||A'P + PA - PBR^-1B'P + Q||_F / (||Q||_F + 2 ||A'P||_F + ||PBR^-1B'P||_F). */
int mbss_lqr_care(int n, const double *A, const double *B, const double *Q, double R,
                  const char *q_names, const char *r_name, double *K, double *P, double *res,
                  char *why, size_t whylen);

/* a stabilising gain K (1 x n) of a controllable single-input pair: eig(A - B K) are the
 * eigenvalues of A reflected into the left half-plane, real parts at least 1e-3 max(1, |eig|max)
 * from the imaginary axis (Ackermann); the start of the LQR's fallback Newton-Kleinman */
int mbss_stabilise(int n, const double *A, const double *B, double *K, char *why, size_t whylen);

/* -- kernels (exported for the models and the tests) ------------------------------------------ */

/* X = A^-1 Bm, A n x n (n <= 64), Bm n x nrhs (nrhs <= 64): LU with partial pivoting */
int mbss_solve(int n, int nrhs, const double *A, const double *Bm, double *X,
               char *why, size_t whylen);

/* numerical rank of M (rows x cols, rows * cols <= 64) as numpy.linalg.matrix_rank: the number
 * of singular values above max(sv) * max(rows, cols) * eps (one-sided Jacobi SVD) */
int mbss_rank(int rows, int cols, const double *M, int *rank, char *why, size_t whylen);

/* eigenvalues of a symmetric S (n x n, n <= MBSS_NUM_MAXN; used as (S + S') / 2), ascending
 * (cyclic Jacobi rotations) */
int mbss_sym_eig(int n, const double *S, double *w, char *why, size_t whylen);

/* eigenvalues re[k] + i im[k] of a general A (n x n, n <= 2 MBSS_NUM_MAXN): balancing,
 * Hessenberg reduction and the Francis double-shift QR; a complex pair is stored with the
 * positive imaginary part first */
int mbss_eig(int n, const double *A, double *re, double *im, char *why, size_t whylen);

#ifdef __cplusplus
}
#endif

#endif /* MBSS_NUMERICS_H */
