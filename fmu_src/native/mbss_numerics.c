/* mbss_numerics.c - the numerical core of the native mbss FMUs (see mbss_numerics.h).
 *
 * C99, libc and libm only; no allocation (every work array is on the stack, the largest the
 * 64 x 64 matrices of mbss_solve, 64 KiB, and of a Lyapunov solve, 32 KiB); no state.
 * Methods: expm by scaling and squaring with the Pade approximants of mbss_design.expm
 * (Higham 2005), in its order of operations; Ackermann's formula with np.poly's coefficients
 * and Horner's scheme, as mbss_design.place_gain; numerical rank by a one-sided Jacobi SVD with
 * numpy.linalg.matrix_rank's threshold; symmetric eigenvalues by cyclic Jacobi rotations;
 * general eigenvalues by balancing, Hessenberg reduction and the Francis double-shift QR; the
 * Riccati equation by the matrix sign function of the Hamiltonian (Byers 1987, determinant
 * scaling) followed by Newton-Kleinman steps in defect-correction form (each a Lyapunov solve,
 * Kronecker form, LU with partial pivoting) until the residual stops falling, or by
 * Newton-Kleinman from a stabilising Ackermann gain where the sign function's subspace is too
 * ill-conditioned. */
#include "mbss_numerics.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EMAX (MBSS_NUM_MAXN + 2) /* the augmented matrices of a zero-order hold */
#define HMAX (2 * MBSS_NUM_MAXN) /* the Hamiltonian */
#define KMAX (MBSS_NUM_MAXN * MBSS_NUM_MAXN) /* the Kronecker form of a Lyapunov equation */
#define NAMELEN 32
#define EPS DBL_EPSILON

/* -- messages ---------------------------------------------------------------------------------- */

static int fail(char *why, size_t whylen, int code, const char *fmt, ...)
{
    if (why != NULL && whylen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(why, whylen, fmt, ap);
        va_end(ap);
    }
    return code;
}

/* x as Python's repr(float) writes it: the shortest digits that read back as x, positional
 * for 1e-4 <= |x| < 1e16 ("-5.0", "0.001"), else scientific ("1e-05", "1.5e+16") */
static void fmt_num(char *buf, size_t len, double x)
{
    char tmp[40], digits[24];
    int prec, nd = 0, e10;
    const char *p = tmp;
    if (isnan(x) || isinf(x)) {
        snprintf(buf, len, "%s", isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf"));
        return;
    }
    for (prec = 1; prec < 17; prec++) {
        snprintf(tmp, sizeof tmp, "%.*e", prec - 1, x);
        if (strtod(tmp, NULL) == x) break;
    }
    snprintf(tmp, sizeof tmp, "%.*e", prec - 1, x);
    if (*p == '-') p++;
    for (; *p != '\0' && *p != 'e'; p++)
        if (*p >= '0' && *p <= '9') digits[nd++] = *p;
    e10 = atoi(p + 1);
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    digits[nd] = '\0';
    if (e10 < -4 || e10 >= 16) {
        snprintf(buf, len, "%s%c%s%.*se%c%02d", signbit(x) ? "-" : "", digits[0],
                 nd > 1 ? "." : "", nd - 1, digits + 1, e10 < 0 ? '-' : '+', abs(e10));
    } else if (e10 < 0) {
        snprintf(buf, len, "%s0.%.*s%s", signbit(x) ? "-" : "", -e10 - 1, "0000", digits);
    } else {
        char ip[24], fp[24];
        int k;
        for (k = 0; k <= e10; k++) ip[k] = k < nd ? digits[k] : '0';
        ip[e10 + 1] = '\0';
        snprintf(fp, sizeof fp, "%s", nd > e10 + 1 ? digits + e10 + 1 : "0");
        snprintf(buf, len, "%s%.17s.%.17s", signbit(x) ? "-" : "", ip, fp);
    }
}

/* a list of values as Python prints a list of floats: "[-1.0, 0.0, 9.0]" */
static void fmt_list(char *buf, size_t len, int n, const double *x)
{
    size_t used = 0;
    int k;
    buf[0] = '\0';
    for (k = 0; k < n && used + 1 < len; k++) {
        char num[40];
        fmt_num(num, sizeof num, x[k]);
        used += (size_t)snprintf(buf + used, len - used, "%s%s", k ? ", " : "[", num);
    }
    if (used + 1 < len) snprintf(buf + used, len - used, "]");
}

/* "p1,p2,p3" (spaces allowed) into n names and their join "p1, p2, p3"; NULL: prefix1..n */
typedef struct {
    char name[MBSS_NUM_MAXN][NAMELEN];
    char joined[MBSS_NUM_MAXN * (NAMELEN + 2)];
} Names;

static int parse_names(int n, const char *names, const char *prefix, Names *out,
                       char *why, size_t whylen)
{
    int count = 0, k;
    const char *p = names;
    if (names == NULL) {
        for (k = 0; k < n; k++) snprintf(out->name[k], NAMELEN, "%s%d", prefix, k + 1);
        count = n;
    } else {
        while (*p != '\0') {
            const char *start, *end;
            while (*p == ' ') p++;
            start = p;
            while (*p != '\0' && *p != ',') p++;
            end = p;
            while (end > start && end[-1] == ' ') end--;
            if (count < n && end - start > 0 && end - start < NAMELEN)
                snprintf(out->name[count], NAMELEN, "%.*s", (int)(end - start), start);
            else if (count < n)
                return fail(why, whylen, MBSS_NUM_EARG, "names: expected %d comma-separated "
                            "names of 1 to %d characters, got \"%s\"", n, NAMELEN - 1, names);
            count++;
            if (*p == ',') p++;
        }
    }
    if (count != n)
        return fail(why, whylen, MBSS_NUM_EARG, "names: expected %d comma-separated names, "
                    "got %d (\"%s\")", n, count, names);
    out->joined[0] = '\0';
    for (k = 0; k < n; k++) {
        if (k) strcat(out->joined, ", ");
        strcat(out->joined, out->name[k]);
    }
    return MBSS_NUM_OK;
}

static int require_finite(int count, const double *x, const char *what, char *why,
                          size_t whylen)
{
    int k;
    for (k = 0; k < count; k++)
        if (!isfinite(x[k])) {
            char num[40];
            fmt_num(num, sizeof num, x[k]);
            return fail(why, whylen, MBSS_NUM_ENONFINITE, "%s must be finite, got %s at "
                        "entry %d (row-major)", what, num, k);
        }
    return MBSS_NUM_OK;
}

/* -- small dense kernels (row-major, compact: leading dimension = number of columns) ----------- */

static void matmul(int n, int k, int m, const double *a, const double *b, double *c)
{
    int i, j, l;
    for (i = 0; i < n; i++)
        for (j = 0; j < m; j++) {
            double s = 0.0;
            for (l = 0; l < k; l++) s += a[i * k + l] * b[l * m + j];
            c[i * m + j] = s;
        }
}

static void identity(int n, double *a)
{
    int i;
    memset(a, 0, sizeof(double) * (size_t)(n * n));
    for (i = 0; i < n; i++) a[i * n + i] = 1.0;
}

static double norm1(int n, const double *a) /* the largest column sum of |a| */
{
    double best = 0.0;
    int i, j;
    for (j = 0; j < n; j++) {
        double s = 0.0;
        for (i = 0; i < n; i++) s += fabs(a[i * n + j]);
        if (s > best || isnan(s)) best = s;
    }
    return best;
}

static double normf(int count, const double *a) /* the 2-norm, scaled: no overflow */
{
    double big = 0.0, s = 0.0;
    int k;
    for (k = 0; k < count; k++) big = fabs(a[k]) > big ? fabs(a[k]) : big;
    if (big == 0.0 || !isfinite(big)) return big;
    for (k = 0; k < count; k++) s += (a[k] / big) * (a[k] / big);
    return big * sqrt(s);
}

/* LU with partial pivoting in place; 0 on success, -1 if a pivot is exactly zero (LAPACK's
 * test); logdet receives log|det a| */
static int lu_factor(int n, double *a, int *piv, double *logdet)
{
    int i, j, k;
    *logdet = 0.0;
    for (k = 0; k < n; k++) {
        int p = k;
        double amax = fabs(a[k * n + k]);
        for (i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > amax) amax = fabs(a[i * n + k]), p = i;
        piv[k] = p;
        if (amax == 0.0 || isnan(amax)) return -1;
        if (p != k)
            for (j = 0; j < n; j++) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j], a[p * n + j] = t;
            }
        *logdet += log(amax);
        for (i = k + 1; i < n; i++) {
            double f = a[i * n + k] /= a[k * n + k];
            if (f != 0.0)
                for (j = k + 1; j < n; j++) a[i * n + j] -= f * a[k * n + j];
        }
    }
    return 0;
}

static void lu_solve(int n, const double *lu, const int *piv, int nrhs, double *b)
{
    int i, j, k;
    for (k = 0; k < n; k++)
        if (piv[k] != k)
            for (j = 0; j < nrhs; j++) {
                double t = b[k * nrhs + j];
                b[k * nrhs + j] = b[piv[k] * nrhs + j], b[piv[k] * nrhs + j] = t;
            }
    for (j = 0; j < nrhs; j++) {
        for (i = 1; i < n; i++)
            for (k = 0; k < i; k++) b[i * nrhs + j] -= lu[i * n + k] * b[k * nrhs + j];
        for (i = n - 1; i >= 0; i--) {
            for (k = i + 1; k < n; k++) b[i * nrhs + j] -= lu[i * n + k] * b[k * nrhs + j];
            b[i * nrhs + j] /= lu[i * n + i];
        }
    }
}

int mbss_solve(int n, int nrhs, const double *A, const double *Bm, double *X, char *why,
               size_t whylen)
{
    double lu[KMAX * KMAX], x[KMAX * KMAX], logdet;
    int piv[KMAX], rc;
    if (n < 1 || n > KMAX || nrhs < 1 || nrhs > KMAX || !A || !Bm || !X)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_solve: expected 1 <= n, nrhs <= %d and "
                    "non-NULL matrices, got n = %d, nrhs = %d", KMAX, n, nrhs);
    if ((rc = require_finite(n * n, A, "A", why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = require_finite(n * nrhs, Bm, "B", why, whylen)) != MBSS_NUM_OK) return rc;
    memcpy(lu, A, sizeof(double) * (size_t)(n * n));
    memcpy(x, Bm, sizeof(double) * (size_t)(n * nrhs));
    if (lu_factor(n, lu, piv, &logdet) != 0)
        return fail(why, whylen, MBSS_NUM_ESINGULAR, "A is singular (a zero pivot in its LU "
                    "factorisation)");
    lu_solve(n, lu, piv, nrhs, x);
    if ((rc = require_finite(n * nrhs, x, "the solution", why, whylen)) != MBSS_NUM_OK)
        return rc;
    memcpy(X, x, sizeof(double) * (size_t)(n * nrhs));
    return MBSS_NUM_OK;
}

/* -- the matrix exponential -------------------------------------------------------------------- */

/* Pade approximants of exp by degree m: theta_m and b_0..b_m (Higham 2005, table 2.3), those
 * of mbss_design._PADE */
static const double PADE_THETA[5] = {1.495585217958292e-2, 2.539398330063230e-1,
                                     9.504178996162932e-1, 2.097847961257068e0,
                                     5.371920351148152e0};
static const int PADE_LEN[5] = {4, 6, 8, 10, 14};
static const double PADE_B[5][14] = {
    {120.0, 60.0, 12.0, 1.0},
    {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0},
    {17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0},
    {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0,
     110880.0, 3960.0, 90.0, 1.0},
    {64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
     129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
     40840800.0, 960960.0, 16380.0, 182.0, 1.0}};

/* u = a sum_j b_{2j+1} a^{2j}, v = sum_j b_{2j} a^{2j} for the chosen degree */
static void pade_uv(int n, const double *a, int deg, double *u, double *v)
{
    double powers[7][EMAX * EMAX], usum[EMAX * EMAX] = {0.0};
    int np = PADE_LEN[deg] / 2, j, k, nn = n * n;
    identity(n, powers[0]);
    matmul(n, n, n, a, a, powers[1]);
    for (j = 2; j < np; j++) matmul(n, n, n, powers[j - 1], powers[1], powers[j]);
    for (k = 0; k < nn; k++) {
        double su = 0.0, sv = 0.0;
        for (j = 0; j < np; j++) {
            su += PADE_B[deg][2 * j + 1] * powers[j][k];
            sv += PADE_B[deg][2 * j] * powers[j][k];
        }
        usum[k] = su, v[k] = sv;
    }
    matmul(n, n, n, a, usum, u);
}

static int expm_core(int n, const double *A, double *out, char *why, size_t whylen)
{
    double a[EMAX * EMAX], u[EMAX * EMAX], v[EMAX * EMAX], num[EMAX * EMAX], sq[EMAX * EMAX];
    double norm = norm1(n, A), logdet;
    int deg = 0, squarings = 0, piv[EMAX], k, nn = n * n;
    while (deg < 4 && norm > PADE_THETA[deg]) deg++;
    memcpy(a, A, sizeof(double) * (size_t)nn);
    if (norm > PADE_THETA[deg]) { /* the degree-13 approximant of a / 2^s, squared s times */
        squarings = (int)ceil(log2(norm / PADE_THETA[deg]));
        for (k = 0; k < nn; k++) a[k] = a[k] / ldexp(1.0, squarings);
    }
    pade_uv(n, a, deg, u, v);
    for (k = 0; k < nn; k++) num[k] = v[k] + u[k], v[k] = v[k] - u[k];
    if (lu_factor(n, v, piv, &logdet) != 0)
        return fail(why, whylen, MBSS_NUM_ESINGULAR, "expm: the Pade denominator is singular");
    lu_solve(n, v, piv, n, num);
    for (; squarings > 0; squarings--) {
        matmul(n, n, n, num, num, sq);
        memcpy(num, sq, sizeof(double) * (size_t)nn);
    }
    for (k = 0; k < nn; k++)
        if (!isfinite(num[k])) {
            char nm[40];
            fmt_num(nm, sizeof nm, norm);
            return fail(why, whylen, MBSS_NUM_ENONFINITE, "expm: the exponential overflows "
                        "(||A||_1 = %s)", nm);
        }
    memcpy(out, num, sizeof(double) * (size_t)nn);
    return MBSS_NUM_OK;
}

int mbss_expm(int n, const double *A, double *expA, char *why, size_t whylen)
{
    int rc;
    if (n < 1 || n > EMAX || !A || !expA)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_expm: expected 1 <= n <= %d and non-NULL "
                    "matrices, got n = %d", EMAX, n);
    if ((rc = require_finite(n * n, A, "A", why, whylen)) != MBSS_NUM_OK) return rc;
    return expm_core(n, A, expA, why, whylen);
}

int mbss_zoh(int n, int m, const double *A, const double *B, double h, double *Ad, double *Bd,
             char *why, size_t whylen)
{
    double aug[EMAX * EMAX], phi[EMAX * EMAX];
    int i, j, rc, N = n + m;
    if (n < 1 || n > MBSS_NUM_MAXN || m < 1 || m > 2 || !A || !B || !Ad || !Bd)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_zoh: expected 1 <= n <= %d, 1 <= m <= 2 "
                    "and non-NULL matrices, got n = %d, m = %d", MBSS_NUM_MAXN, n, m);
    if ((rc = require_finite(n * n, A, "A", why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = require_finite(n * m, B, "B", why, whylen)) != MBSS_NUM_OK) return rc;
    if (!isfinite(h)) {
        char num[40];
        fmt_num(num, sizeof num, h);
        return fail(why, whylen, MBSS_NUM_ENONFINITE, "h must be finite, got %s", num);
    }
    memset(aug, 0, sizeof aug);
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) aug[i * N + j] = A[i * n + j] * h;
        for (j = 0; j < m; j++) aug[i * N + n + j] = B[i * m + j] * h;
    }
    if ((rc = expm_core(N, aug, phi, why, whylen)) != MBSS_NUM_OK) return rc;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) Ad[i * n + j] = phi[i * N + j];
        for (j = 0; j < m; j++) Bd[i * m + j] = phi[i * N + n + j];
    }
    return MBSS_NUM_OK;
}

/* -- rank, symmetric and general eigenvalues --------------------------------------------------- */

/* the singular values of a (rows x cols, overwritten) by one-sided Jacobi (Hestenes): rotate
 * column pairs until all are orthogonal to working precision; sv[j] = |column j| */
static void jacobi_sv(int rows, int cols, double *a, double *sv)
{
    int sweep, p, q, i, rotated = 1;
    for (sweep = 0; sweep < 80 && rotated; sweep++) {
        rotated = 0;
        for (p = 0; p < cols - 1; p++)
            for (q = p + 1; q < cols; q++) {
                double al = 0.0, be = 0.0, ga = 0.0, zeta, t, c, s;
                for (i = 0; i < rows; i++) {
                    al += a[i * cols + p] * a[i * cols + p];
                    be += a[i * cols + q] * a[i * cols + q];
                    ga += a[i * cols + p] * a[i * cols + q];
                }
                if (ga == 0.0 || fabs(ga) <= EPS * sqrt(al) * sqrt(be)) continue;
                zeta = (be - al) / (2.0 * ga);
                t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + hypot(1.0, zeta));
                if (t == 0.0) continue;
                c = 1.0 / sqrt(1.0 + t * t), s = c * t;
                rotated = 1;
                for (i = 0; i < rows; i++) {
                    double ap = a[i * cols + p], aq = a[i * cols + q];
                    a[i * cols + p] = c * ap - s * aq;
                    a[i * cols + q] = s * ap + c * aq;
                }
            }
    }
    for (q = 0; q < cols; q++) {
        double s = 0.0;
        for (i = 0; i < rows; i++) s += a[i * cols + q] * a[i * cols + q];
        sv[q] = sqrt(s);
    }
}

static int rank_core(int rows, int cols, const double *M)
{
    double a[KMAX], sv[KMAX], smax = 0.0, tol;
    int k, rank = 0;
    memcpy(a, M, sizeof(double) * (size_t)(rows * cols));
    jacobi_sv(rows, cols, a, sv);
    for (k = 0; k < cols; k++) smax = sv[k] > smax ? sv[k] : smax;
    tol = smax * (rows > cols ? rows : cols) * EPS;
    for (k = 0; k < cols; k++) rank += sv[k] > tol;
    return rank;
}

int mbss_rank(int rows, int cols, const double *M, int *rank, char *why, size_t whylen)
{
    int rc;
    if (rows < 1 || cols < 1 || rows * cols > KMAX || !M || !rank)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_rank: expected rows, cols >= 1 with "
                    "rows * cols <= %d, got %d x %d", KMAX, rows, cols);
    if ((rc = require_finite(rows * cols, M, "M", why, whylen)) != MBSS_NUM_OK) return rc;
    *rank = rank_core(rows, cols, M);
    return MBSS_NUM_OK;
}

static int cmp_double(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return (a > b) - (a < b);
}

/* eigenvalues of the symmetric a (n x n, overwritten) by cyclic Jacobi, ascending */
static void sym_eig_core(int n, double *a, double *w)
{
    int sweep, p, q, k;
    for (sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, all = 0.0;
        for (k = 0; k < n * n; k++) all += a[k] * a[k];
        for (p = 0; p < n; p++)
            for (q = p + 1; q < n; q++) off += a[p * n + q] * a[p * n + q];
        if (off == 0.0 || off <= 1e-36 * all) break;
        for (p = 0; p < n - 1; p++)
            for (q = p + 1; q < n; q++) {
                double apq = a[p * n + q], theta, t, c, s;
                if (apq == 0.0) continue;
                theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + hypot(1.0, theta));
                c = 1.0 / sqrt(1.0 + t * t), s = c * t;
                for (k = 0; k < n; k++) { /* columns p, q: a J */
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq, a[k * n + q] = s * akp + c * akq;
                }
                for (k = 0; k < n; k++) { /* rows p, q: J' a J */
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk, a[q * n + k] = s * apk + c * aqk;
                }
                a[p * n + q] = a[q * n + p] = 0.0;
            }
    }
    for (k = 0; k < n; k++) w[k] = a[k * n + k];
    qsort(w, (size_t)n, sizeof(double), cmp_double);
}

int mbss_sym_eig(int n, const double *S, double *w, char *why, size_t whylen)
{
    double a[KMAX];
    int rc, i, j;
    if (n < 1 || n > MBSS_NUM_MAXN || !S || !w)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_sym_eig: expected 1 <= n <= %d and "
                    "non-NULL arrays, got n = %d", MBSS_NUM_MAXN, n);
    if ((rc = require_finite(n * n, S, "S", why, whylen)) != MBSS_NUM_OK) return rc;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) a[i * n + j] = 0.5 * (S[i * n + j] + S[j * n + i]);
    sym_eig_core(n, a, w);
    return MBSS_NUM_OK;
}

/* 1-based indexing into the (n + 1) x (n + 1) work array of the eigenvalue routines, after
 * EISPACK's balanc, elmhes and hqr (as in Numerical Recipes, 2nd ed., 11.5-11.6) */
#define H_(i, j) h[(i) * (HMAX + 1) + (j)]

static void balance(int n, double *h)
{
    int done = 0, i, j;
    while (!done) {
        done = 1;
        for (i = 1; i <= n; i++) {
            double r = 0.0, c = 0.0, f = 1.0, g, s;
            for (j = 1; j <= n; j++)
                if (j != i) c += fabs(H_(j, i)), r += fabs(H_(i, j));
            if (c == 0.0 || r == 0.0) continue;
            g = r / 2.0, s = c + r;
            while (c < g) f *= 2.0, c *= 4.0;
            g = r * 2.0;
            while (c > g) f /= 2.0, c /= 4.0;
            if ((c + r) / f < 0.95 * s) {
                done = 0;
                for (j = 1; j <= n; j++) H_(i, j) /= f;
                for (j = 1; j <= n; j++) H_(j, i) *= f;
            }
        }
    }
}

static void hessenberg(int n, double *h) /* Gaussian elimination with pivoting */
{
    int m, i, j;
    for (m = 2; m < n; m++) {
        double x = 0.0;
        i = m;
        for (j = m; j <= n; j++)
            if (fabs(H_(j, m - 1)) > fabs(x)) x = H_(j, m - 1), i = j;
        if (i != m) {
            for (j = m - 1; j <= n; j++) { double t = H_(i, j); H_(i, j) = H_(m, j); H_(m, j) = t; }
            for (j = 1; j <= n; j++) { double t = H_(j, i); H_(j, i) = H_(j, m); H_(j, m) = t; }
        }
        if (x != 0.0)
            for (i = m + 1; i <= n; i++) {
                double y = H_(i, m - 1);
                if (y == 0.0) continue;
                y /= x;
                H_(i, m - 1) = 0.0;
                for (j = m; j <= n; j++) H_(i, j) -= y * H_(m, j);
                for (j = 1; j <= n; j++) H_(j, m) += y * H_(j, i);
            }
    }
}

/* one Francis double-shift QR sweep on rows/columns l..nn of the Hessenberg h, shifts given by
 * x, y, w (the trailing 2 x 2 block's trace and determinant data) */
static void francis_sweep(double *h, int l, int nn, double x, double y, double w)
{
    double p = 0, q = 0, r = 0, s, z, u, v;
    int m, i, j, k, mmin;
    for (m = nn - 2; m >= l; m--) { /* where two small subdiagonals allow the sweep to start */
        z = H_(m, m);
        r = x - z, s = y - z;
        p = (r * s - w) / H_(m + 1, m) + H_(m, m + 1);
        q = H_(m + 1, m + 1) - z - r - s;
        r = H_(m + 2, m + 1);
        s = fabs(p) + fabs(q) + fabs(r);
        p /= s, q /= s, r /= s;
        if (m == l) break;
        u = fabs(H_(m, m - 1)) * (fabs(q) + fabs(r));
        v = fabs(p) * (fabs(H_(m - 1, m - 1)) + fabs(z) + fabs(H_(m + 1, m + 1)));
        if (u + v == v) break;
    }
    for (i = m + 2; i <= nn; i++) {
        H_(i, i - 2) = 0.0;
        if (i != m + 2) H_(i, i - 3) = 0.0;
    }
    for (k = m; k <= nn - 1; k++) {
        if (k != m) {
            p = H_(k, k - 1), q = H_(k + 1, k - 1), r = (k != nn - 1) ? H_(k + 2, k - 1) : 0.0;
            if ((x = fabs(p) + fabs(q) + fabs(r)) != 0.0) p /= x, q /= x, r /= x;
        }
        s = copysign(sqrt(p * p + q * q + r * r), p);
        if (s == 0.0) continue;
        if (k == m) {
            if (l != m) H_(k, k - 1) = -H_(k, k - 1);
        } else {
            H_(k, k - 1) = -s * x;
        }
        p += s, x = p / s, y = q / s, z = r / s, q /= p, r /= p;
        for (j = k; j <= nn; j++) {
            p = H_(k, j) + q * H_(k + 1, j);
            if (k != nn - 1) p += r * H_(k + 2, j), H_(k + 2, j) -= p * z;
            H_(k + 1, j) -= p * y, H_(k, j) -= p * x;
        }
        mmin = nn < k + 3 ? nn : k + 3;
        for (i = l; i <= mmin; i++) {
            p = x * H_(i, k) + y * H_(i, k + 1);
            if (k != nn - 1) p += z * H_(i, k + 2), H_(i, k + 2) -= p * r;
            H_(i, k + 1) -= p * q, H_(i, k) -= p;
        }
    }
}

/* the two eigenvalues of the trailing 2 x 2 block at nn - 1, nn (t: the accumulated shift) */
static void block2(double *h, int nn, double t, double *wr, double *wi)
{
    double x = H_(nn, nn), y = H_(nn - 1, nn - 1), w = H_(nn, nn - 1) * H_(nn - 1, nn);
    double p = 0.5 * (y - x), q = p * p + w, z = sqrt(fabs(q));
    x += t;
    if (q >= 0.0) {
        z = p + copysign(z, p);
        wr[nn - 1] = wr[nn] = x + z;
        if (z != 0.0) wr[nn] = x - w / z;
        wi[nn - 1] = wi[nn] = 0.0;
    } else {
        wr[nn - 1] = wr[nn] = x + p;
        wi[nn - 1] = z, wi[nn] = -z;
    }
}

/* eigenvalues of the upper Hessenberg h (1-based, n x n) into wr[1..n], wi[1..n]; -1 when an
 * eigenvalue takes more than 60 iterations */
static int hqr(int n, double *h, double *wr, double *wi)
{
    double anorm = 0.0, t = 0.0, x, y, w, s;
    int nn = n, l, its, i, j;
    for (i = 1; i <= n; i++)
        for (j = (i > 1 ? i - 1 : 1); j <= n; j++) anorm += fabs(H_(i, j));
    while (nn >= 1) {
        its = 0;
        do {
            for (l = nn; l >= 2; l--) { /* a negligible subdiagonal splits the matrix */
                s = fabs(H_(l - 1, l - 1)) + fabs(H_(l, l));
                if (s == 0.0) s = anorm;
                if (fabs(H_(l, l - 1)) + s == s) {
                    H_(l, l - 1) = 0.0;
                    break;
                }
            }
            x = H_(nn, nn);
            if (l == nn) {
                wr[nn] = x + t, wi[nn--] = 0.0;
            } else if (l == nn - 1) {
                block2(h, nn, t, wr, wi);
                nn -= 2;
            } else {
                if (its == 60) return -1;
                y = H_(nn - 1, nn - 1), w = H_(nn, nn - 1) * H_(nn - 1, nn);
                if (its == 10 || its == 20 || its == 40) { /* exceptional shifts */
                    t += x;
                    for (i = 1; i <= nn; i++) H_(i, i) -= x;
                    s = fabs(H_(nn, nn - 1)) + fabs(H_(nn - 1, nn - 2));
                    y = x = 0.75 * s, w = -0.4375 * s * s;
                }
                ++its;
                francis_sweep(h, l, nn, x, y, w);
            }
        } while (l < nn - 1);
    }
    return 0;
}

static int eig_core(int n, const double *A, double *re, double *im)
{
    double h[(HMAX + 1) * (HMAX + 1)], wr[HMAX + 1], wi[HMAX + 1];
    int i, j;
    for (i = 1; i <= n; i++)
        for (j = 1; j <= n; j++) H_(i, j) = A[(i - 1) * n + (j - 1)];
    balance(n, h);
    hessenberg(n, h);
    if (hqr(n, h, wr, wi) != 0) return -1;
    for (i = 0; i < n; i++) re[i] = wr[i + 1], im[i] = wi[i + 1];
    return 0;
}

int mbss_eig(int n, const double *A, double *re, double *im, char *why, size_t whylen)
{
    int rc;
    if (n < 1 || n > HMAX || !A || !re || !im)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_eig: expected 1 <= n <= %d and non-NULL "
                    "arrays, got n = %d", HMAX, n);
    if ((rc = require_finite(n * n, A, "A", why, whylen)) != MBSS_NUM_OK) return rc;
    if (eig_core(n, A, re, im) != 0)
        return fail(why, whylen, MBSS_NUM_ENOCONV, "mbss_eig: the QR iteration did not "
                    "converge");
    return MBSS_NUM_OK;
}

/* -- pole placement ---------------------------------------------------------------------------- */

/* the controllability matrix [b, A b, ..., A^(n-1) b] of a single input b (row-major n x n) */
static void ctrb1(int n, const double *A, const double *b, double *W)
{
    int i, j, k;
    for (i = 0; i < n; i++) W[i * n] = b[i];
    for (j = 1; j < n; j++)
        for (i = 0; i < n; i++) {
            double s = 0.0;
            for (k = 0; k < n; k++) s += A[i * n + k] * W[k * n + j - 1];
            W[i * n + j] = s;
        }
}

/* "<names>: (A, B) is not controllable (rank r < n); ..." or MBSS_NUM_OK */
static int require_controllable(int n, const double *A, const double *b, const char *who,
                                const char *what, char *why, size_t whylen)
{
    double W[KMAX];
    int rank;
    ctrb1(n, A, b, W);
    rank = rank_core(n, n, W);
    if (rank < n)
        return fail(why, whylen, MBSS_NUM_EUNCONTROLLABLE, "%s: %s (rank %d < %d); check the "
                    "operating point and physical parameters", who, what, rank, n);
    return MBSS_NUM_OK;
}

/* K = e_n' ctrb(A, b)^-1 phi(A), phi(s) = s^n + coef[1] s^(n-1) + ... + coef[n] (coef[0] = 1)
 * evaluated by Horner's scheme, as mbss_design._ackermann */
static int ackermann_poly(int n, const double *A, const double *b, const double *coef, double *K)
{
    double phi[KMAX], tmp[KMAX], W[KMAX], Wt[KMAX], row[MBSS_NUM_MAXN], logdet;
    int piv[MBSS_NUM_MAXN], i, j, k;
    memset(phi, 0, sizeof phi);
    for (k = 0; k <= n; k++) { /* phi = phi A + c_k I */
        matmul(n, n, n, phi, A, tmp);
        for (i = 0; i < n * n; i++) phi[i] = tmp[i];
        for (i = 0; i < n; i++) phi[i * n + i] += coef[k];
    }
    ctrb1(n, A, b, W);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) Wt[i * n + j] = W[j * n + i];
    for (i = 0; i < n; i++) row[i] = i == n - 1 ? 1.0 : 0.0;
    if (lu_factor(n, Wt, piv, &logdet) != 0) return -1;
    lu_solve(n, Wt, piv, 1, row);
    for (j = 0; j < n; j++) {
        double s = 0.0;
        for (i = 0; i < n; i++) s += row[i] * phi[i * n + j];
        K[j] = s;
    }
    return 0;
}

/* Ackermann for real poles, the coefficients as np.poly's (convolve with (1, -pole_k)) */
static int ackermann(int n, const double *A, const double *b, const double *poles, double *K)
{
    double coef[MBSS_NUM_MAXN + 1];
    int j, k;
    coef[0] = 1.0;
    for (k = 0; k < n; k++) {
        coef[k + 1] = -poles[k] * coef[k];
        for (j = k; j >= 1; j--) coef[j] = coef[j] + -poles[k] * coef[j - 1];
    }
    return ackermann_poly(n, A, b, coef, K);
}

/* a stabilising gain of a controllable (A, b): the open-loop eigenvalues reflected into the
 * left half-plane, at least delta from the imaginary axis (delta = 1e-3 max(1, |lambda|max)) */
static int stabilising_gain(int n, const double *A, const double *b, double *K)
{
    double re[MBSS_NUM_MAXN], im[MBSS_NUM_MAXN], coef[MBSS_NUM_MAXN + 1], big = 1.0, delta;
    int j, k, deg = 0;
    if (eig_core(n, A, re, im) != 0) return -1;
    for (k = 0; k < n; k++) big = hypot(re[k], im[k]) > big ? hypot(re[k], im[k]) : big;
    delta = 1e-3 * big;
    coef[0] = 1.0;
    for (k = 0; k < n; k++) {
        double p = -(fabs(re[k]) > delta ? fabs(re[k]) : delta);
        if (im[k] < 0.0) continue; /* the pair is multiplied in once, at its + member */
        if (im[k] == 0.0) { /* times (s - p) */
            coef[deg + 1] = -p * coef[deg];
            for (j = deg; j >= 1; j--) coef[j] -= p * coef[j - 1];
            deg += 1;
        } else { /* times (s^2 - 2 p s + p^2 + im^2) */
            double c1 = -2.0 * p, c2 = p * p + im[k] * im[k];
            coef[deg + 2] = c2 * coef[deg];
            coef[deg + 1] = c1 * coef[deg] + (deg >= 1 ? c2 * coef[deg - 1] : 0.0);
            for (j = deg; j >= 1; j--)
                coef[j] += c1 * coef[j - 1] + (j >= 2 ? c2 * coef[j - 2] : 0.0);
            deg += 2;
        }
    }
    return deg == n ? ackermann_poly(n, A, b, coef, K) : -1;
}

int mbss_stabilise(int n, const double *A, const double *B, double *K, char *why, size_t whylen)
{
    double out[MBSS_NUM_MAXN];
    int rc;
    if (n < 1 || n > MBSS_NUM_MAXN || !A || !B || !K)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_stabilise: expected 1 <= n <= %d and "
                    "non-NULL arrays, got n = %d", MBSS_NUM_MAXN, n);
    if ((rc = require_finite(n * n, A, "A", why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = require_finite(n, B, "B", why, whylen)) != MBSS_NUM_OK) return rc;
    rc = require_controllable(n, A, B, "A, B", "(A, B) is not controllable", why, whylen);
    if (rc != MBSS_NUM_OK) return rc;
    if (stabilising_gain(n, A, B, out) != 0)
        return fail(why, whylen, MBSS_NUM_ENOCONV, "A: its eigenvalues did not converge");
    if ((rc = require_finite(n, out, "the gain", why, whylen)) != MBSS_NUM_OK) return rc;
    memcpy(K, out, sizeof(double) * (size_t)n);
    return MBSS_NUM_OK;
}

/* the checks of mbss_design.place_gain in its order: finite poles, a controllable pair, no
 * pole repeated more often than rank(b) = 1; what: "(A, B) is not controllable" */
static int place_checked(int n, const double *A, const double *b, const double *poles,
                         const Names *nm, const char *what, double *K, char *why,
                         size_t whylen)
{
    double out[MBSS_NUM_MAXN];
    int j, k, rc;
    for (j = 0; j < n; j++)
        if (!isfinite(poles[j])) {
            char num[40];
            fmt_num(num, sizeof num, poles[j]);
            return fail(why, whylen, MBSS_NUM_ENONFINITE, "%s must be finite, got %s",
                        nm->name[j], num);
        }
    rc = require_controllable(n, A, b, nm->joined, what, why, whylen);
    if (rc != MBSS_NUM_OK) return rc;
    for (j = 0; j < n; j++) {
        int count = 0;
        for (k = 0; k < n; k++) count += poles[k] == poles[j];
        if (count > 1) {
            char num[40];
            fmt_num(num, sizeof num, poles[j]);
            return fail(why, whylen, MBSS_NUM_EREPEATED, "%s: pole %s is repeated %d times but "
                        "rank(B) = 1; expected each pole at most 1 time(s)", nm->name[j], num,
                        count);
        }
    }
    if (ackermann(n, A, b, poles, out) != 0)
        return fail(why, whylen, MBSS_NUM_EUNCONTROLLABLE, "%s: %s (its controllability matrix "
                    "is singular to working precision)", nm->joined, what);
    if ((rc = require_finite(n, out, "the gain", why, whylen)) != MBSS_NUM_OK) return rc;
    memcpy(K, out, sizeof(double) * (size_t)n);
    return MBSS_NUM_OK;
}

static int place_args(int n, const double *A, const double *b, const double *poles,
                      const double *K, const char *fn, char *why, size_t whylen)
{
    int rc;
    if (n < 1 || n > MBSS_NUM_MAXN || !A || !b || !poles || !K)
        return fail(why, whylen, MBSS_NUM_EARG, "%s: expected 1 <= n <= %d and non-NULL "
                    "arrays, got n = %d", fn, MBSS_NUM_MAXN, n);
    if ((rc = require_finite(n * n, A, "A", why, whylen)) != MBSS_NUM_OK) return rc;
    return MBSS_NUM_OK;
}

int mbss_place(int n, const double *A, const double *B, const double *poles, const char *names,
               double *K, char *why, size_t whylen)
{
    Names nm;
    int rc = place_args(n, A, B, poles, K, "mbss_place", why, whylen);
    if (rc != MBSS_NUM_OK) return rc;
    if ((rc = require_finite(n, B, "B", why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = parse_names(n, names, "p", &nm, why, whylen)) != MBSS_NUM_OK) return rc;
    return place_checked(n, A, B, poles, &nm, "(A, B) is not controllable", K, why, whylen);
}

int mbss_observer_gain(int n, const double *A, const double *C, const double *poles,
                       const char *names, double *L, char *why, size_t whylen)
{
    double At[KMAX];
    Names nm;
    int i, j, rc = place_args(n, A, C, poles, L, "mbss_observer_gain", why, whylen);
    if (rc != MBSS_NUM_OK) return rc;
    if ((rc = require_finite(n, C, "C", why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = parse_names(n, names, "q", &nm, why, whylen)) != MBSS_NUM_OK) return rc;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) At[i * n + j] = A[j * n + i];
    return place_checked(n, At, C, poles, &nm, "(A, C) is not observable", L, why, whylen);
}

/* -- the Riccati equation ---------------------------------------------------------------------- */

/* res = A'P + PA - P b R^-1 b'P + Q (P symmetric); returns ||res||_F / (||Q||_F + 2 ||A'P||_F
 * + ||P b R^-1 b'P||_F), the relative residual (res may be NULL) */
static double care_residual(int n, const double *A, const double *b, const double *Q, double R,
                            const double *P, double *res)
{
    double AtP[KMAX], PGP[KMAX], r[KMAX], Pb[MBSS_NUM_MAXN], scale;
    int i, j, l;
    for (i = 0; i < n; i++) {
        Pb[i] = 0.0;
        for (l = 0; l < n; l++) Pb[i] += P[i * n + l] * b[l];
        for (j = 0; j < n; j++) {
            double s = 0.0;
            for (l = 0; l < n; l++) s += A[l * n + i] * P[l * n + j];
            AtP[i * n + j] = s;
        }
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            PGP[i * n + j] = Pb[i] * Pb[j] / R;
            r[i * n + j] = AtP[i * n + j] + AtP[j * n + i] - PGP[i * n + j] + Q[i * n + j];
        }
    if (res != NULL) memcpy(res, r, sizeof(double) * (size_t)(n * n));
    scale = normf(n * n, Q) + 2.0 * normf(n * n, AtP) + normf(n * n, PGP);
    return scale > 0.0 ? normf(n * n, r) / scale : normf(n * n, r);
}

/* X with Ak' X + X Ak = -M (n^2 unknowns, Kronecker form, LU with partial pivoting) */
static int lyapunov(int n, const double *Ak, const double *M, double *X)
{
    double T[KMAX * KMAX], x[KMAX], logdet;
    int piv[KMAX], nn = n * n, i, j, l;
    memset(T, 0, sizeof(double) * (size_t)(nn * nn));
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            int row = i * n + j;
            for (l = 0; l < n; l++) {
                T[row * nn + l * n + j] += Ak[l * n + i]; /* (Ak' X)_ij */
                T[row * nn + i * n + l] += Ak[l * n + j]; /* (X Ak)_ij */
            }
            x[row] = -M[row];
        }
    if (lu_factor(nn, T, piv, &logdet) != 0) return -1;
    lu_solve(nn, T, piv, 1, x);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) X[i * n + j] = 0.5 * (x[i * n + j] + x[j * n + i]);
    for (i = 0; i < nn; i++)
        if (!isfinite(X[i])) return -1;
    return 0;
}

/* one Newton-Kleinman step in its defect-correction form: with K = R^-1 b'P, A_k = A - b K,
 * X = P + D where A_k' D + D A_k = -res(P) (the same iterate as A_k' X + X A_k = -(Q + K'R K),
 * but the Lyapunov solve's rounding errors scale with the small residual, not with P) */
static int newton_step(int n, const double *A, const double *b, const double *Q, double R,
                       const double *P, double *X)
{
    double K[MBSS_NUM_MAXN], Ak[KMAX], res[KMAX], D[KMAX];
    int i, j;
    for (j = 0; j < n; j++) {
        double s = 0.0;
        for (i = 0; i < n; i++) s += b[i] * P[i * n + j];
        K[j] = s / R;
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) Ak[i * n + j] = A[i * n + j] - b[i] * K[j];
    care_residual(n, A, b, Q, R, P, res);
    if (lyapunov(n, Ak, res, D) != 0) return -1;
    for (i = 0; i < n * n; i++) X[i] = P[i] + D[i];
    return 0;
}

/* sign(Z) in place (N x N) by the Newton iteration Z <- (c Z + Z^-1 / c) / 2 with determinant
 * scaling c = |det Z|^(-1/N) while far from convergence; -1 when Z becomes singular or the
 * iteration does not settle (eigenvalues on or near the imaginary axis) */
static int matrix_sign(int N, double *Z)
{
    double lu[HMAX * HMAX], inv[HMAX * HMAX], logdet;
    int piv[HMAX], it, k, scaled = 1, extra = 0;
    for (it = 0; it < 100; it++) {
        double c, dnorm = 0.0, znorm = 0.0, diff[HMAX * HMAX], rel;
        memcpy(lu, Z, sizeof(double) * (size_t)(N * N));
        if (lu_factor(N, lu, piv, &logdet) != 0) return -1;
        identity(N, inv);
        lu_solve(N, lu, piv, N, inv);
        c = scaled ? exp(-logdet / N) : 1.0;
        for (k = 0; k < N * N; k++) {
            double znew = 0.5 * (c * Z[k] + inv[k] / c);
            diff[k] = znew - Z[k];
            Z[k] = znew;
        }
        dnorm = norm1(N, diff), znorm = norm1(N, Z);
        if (!isfinite(dnorm) || !isfinite(znorm)) return -1;
        rel = dnorm / znorm;
        if (rel < 1e-2) scaled = 0;
        if (rel < 1e-9) {
            if (extra) return 0;
            extra = 1;
        }
    }
    return -1;
}

/* X (cols x nrhs) minimising ||M X - Rh||_F, M rows x cols of full column rank (Householder QR;
 * M and Rh overwritten); -1 when M is rank deficient to working precision */
static int lstsq(int rows, int cols, double *M, int nrhs, double *Rh, double *X)
{
    double v[HMAX];
    int i, j, k;
    for (k = 0; k < cols; k++) {
        double norm = 0.0, alpha, vv = 0.0;
        for (i = k; i < rows; i++) norm = hypot(norm, M[i * cols + k]);
        if (norm == 0.0) return -1;
        alpha = -copysign(norm, M[k * cols + k]);
        for (i = k; i < rows; i++) v[i] = M[i * cols + k];
        v[k] -= alpha;
        for (i = k; i < rows; i++) vv += v[i] * v[i];
        for (j = k; j < cols + nrhs; j++) { /* reflect the columns of [M Rh] */
            double s = 0.0, *col = j < cols ? M + j : Rh + (j - cols);
            int ld = j < cols ? cols : nrhs;
            for (i = k; i < rows; i++) s += v[i] * col[i * ld];
            s = 2.0 * s / vv;
            for (i = k; i < rows; i++) col[i * ld] -= s * v[i];
        }
        M[k * cols + k] = alpha;
    }
    for (k = cols - 1; k >= 0; k--) {
        if (fabs(M[k * cols + k]) <= EPS * fabs(M[0])) return -1;
        for (j = 0; j < nrhs; j++) {
            double s = Rh[k * nrhs + j];
            for (i = k + 1; i < cols; i++) s -= M[k * cols + i] * X[i * nrhs + j];
            X[k * nrhs + j] = s / M[k * cols + k];
        }
    }
    return 0;
}

/* the stable invariant subspace span [I; P] of the Hamiltonian [[A, -b b'/R], [-Q, -A']] from
 * W = sign(H): [W12; W22 + I] P = -[W11 + I; W21] */
static int care_sign(int n, const double *A, const double *b, const double *Q, double R,
                     double *P)
{
    double H[HMAX * HMAX], M[HMAX * MBSS_NUM_MAXN], Rh[HMAX * MBSS_NUM_MAXN], X[KMAX];
    int N = 2 * n, i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            H[i * N + j] = A[i * n + j];
            H[i * N + n + j] = -b[i] * b[j] / R;
            H[(n + i) * N + j] = -Q[i * n + j];
            H[(n + i) * N + n + j] = -A[j * n + i];
        }
    if (matrix_sign(N, H) != 0) return -1;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            M[i * n + j] = H[i * N + n + j];
            M[(n + i) * n + j] = H[(n + i) * N + n + j] + (i == j);
            Rh[i * n + j] = -(H[i * N + j] + (i == j));
            Rh[(n + i) * n + j] = -H[(n + i) * N + j];
        }
    if (lstsq(N, n, M, n, Rh, X) != 0) return -1;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) P[i * n + j] = 0.5 * (X[i * n + j] + X[j * n + i]);
    return 0;
}

/* Newton-Kleinman from P while the residual falls (from a far start, up to 60 steps until it
 * is below 1e-6; then until it stalls twice or reaches rounding); P and *res: the best */
static void care_refine(int n, const double *A, const double *b, const double *Q, double R,
                        double *P, double *res)
{
    double cur[KMAX], X[KMAX], best = care_residual(n, A, b, Q, R, P, NULL);
    int it, stalls = 0;
    memcpy(cur, P, sizeof(double) * (size_t)(n * n));
    for (it = 0; it < 60 && stalls < 2 && best > 0.0; it++) {
        double r;
        if (newton_step(n, A, b, Q, R, cur, X) != 0) break;
        r = care_residual(n, A, b, Q, R, X, NULL);
        if (r < best) {
            stalls = (r > 0.25 * best && r < 1e-13) ? 2 : 0; /* rounding level: stop */
            best = r;
            memcpy(P, X, sizeof(double) * (size_t)(n * n));
        } else if (best < 1e-6) {
            stalls++;
        }
        memcpy(cur, X, sizeof(double) * (size_t)(n * n));
    }
    *res = best;
}

/* 1 when A - b R^-1 b'P has every eigenvalue in the open left half-plane */
static int stabilises(int n, const double *A, const double *b, double R, const double *P)
{
    double Acl[KMAX] = {0.0}, re[MBSS_NUM_MAXN], im[MBSS_NUM_MAXN];
    int i, j, l, ok = 1;
    for (j = 0; j < n; j++) {
        double s = 0.0;
        for (l = 0; l < n; l++) s += b[l] * P[l * n + j];
        for (i = 0; i < n; i++) Acl[i * n + j] = A[i * n + j] - b[i] * s / R;
    }
    if (eig_core(n, Acl, re, im) != 0) return 0;
    for (i = 0; i < n; i++) ok &= re[i] < 0.0;
    return ok;
}

/* Newton-Kleinman from a stabilising gain K0 (Kleinman 1968: converges to the stabilising
 * solution from any), for when the sign function's subspace is too ill-conditioned to give one
 * (weights so small that the Hamiltonian is nearly block-triangular) */
static int care_from_gain(int n, const double *A, const double *b, const double *Q, double R,
                          double *P, double *res)
{
    double K0[MBSS_NUM_MAXN], Ak[KMAX], M[KMAX];
    int i, j;
    if (stabilising_gain(n, A, b, K0) != 0) return -1;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            Ak[i * n + j] = A[i * n + j] - b[i] * K0[j];
            M[i * n + j] = Q[i * n + j] + K0[i] * R * K0[j];
        }
    if (lyapunov(n, Ak, M, P) != 0) return -1;
    care_refine(n, A, b, Q, R, P, res);
    return 0;
}

/* the refusals of mbss_lqr.lqr_gain on the weights, in its order; Qs: Q symmetrised */
static int lqr_weights(int n, const double *Q, double R, const Names *qn, const char *rname,
                       double *Qs, char *why, size_t whylen)
{
    char num[40], num2[40], list[MBSS_NUM_MAXN * 28], who[sizeof qn->joined];
    double w[MBSS_NUM_MAXN], big;
    int i, j;
    for (i = 0; i < n * n; i++)
        if (!isfinite(Q[i])) {
            fmt_num(num, sizeof num, Q[i]);
            if (i % (n + 1) == 0)
                return fail(why, whylen, MBSS_NUM_ENONFINITE, "%s must be finite, got %s",
                            qn->name[i / n], num);
            return fail(why, whylen, MBSS_NUM_ENONFINITE, "Q must be a finite real matrix, "
                        "got %s in row %d, column %d", num, i / n + 1, i % n + 1);
        }
    fmt_num(num, sizeof num, R);
    if (!isfinite(R))
        return fail(why, whylen, MBSS_NUM_ENONFINITE, "%s must be finite, got %s", rname, num);
    if (!(R > 0.0))
        return fail(why, whylen, MBSS_NUM_EWEIGHT, "%s must be > 0 (input weight), got %s",
                    rname, num);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double a = Q[i * n + j], b = Q[j * n + i];
            if (fabs(a - b) > 1e-8 + 1e-5 * fabs(b)) { /* numpy.allclose(Q, Q') */
                fmt_num(num, sizeof num, a), fmt_num(num2, sizeof num2, b);
                return fail(why, whylen, MBSS_NUM_EWEIGHT, "Q must be symmetric, got Q(%d,%d) "
                            "= %s but Q(%d,%d) = %s", i + 1, j + 1, num, j + 1, i + 1, num2);
            }
            Qs[i * n + j] = 0.5 * (a + b);
        }
    {
        double a[KMAX];
        memcpy(a, Qs, sizeof(double) * (size_t)(n * n));
        sym_eig_core(n, a, w);
    }
    big = fabs(w[0]) > fabs(w[n - 1]) ? fabs(w[0]) : fabs(w[n - 1]);
    if (!(w[0] < -1e-12 * (big > 1.0 ? big : 1.0))) return MBSS_NUM_OK;
    who[0] = '\0';
    for (j = 0; j < n; j++)
        if (Q[j * n + j] < 0.0) {
            if (who[0] != '\0') strcat(who, ", ");
            strcat(who, qn->name[j]);
        }
    fmt_list(list, sizeof list, n, w);
    return fail(why, whylen, MBSS_NUM_EWEIGHT, "%s: Q must be positive semi-definite, "
                "eigenvalues %s", who[0] != '\0' ? who : "Q", list);
}

/* "[-1.0+2.0j, -1.0-2.0j, -3.0+0.0j]" */
static void fmt_complex_list(char *buf, size_t len, int n, const double *re, const double *im)
{
    size_t used = 0;
    int k;
    for (k = 0; k < n && used + 1 < len; k++) {
        char a[40], b[40];
        fmt_num(a, sizeof a, re[k]), fmt_num(b, sizeof b, fabs(im[k]));
        used += (size_t)snprintf(buf + used, len - used, "%s%s%s%sj", k ? ", " : "[", a,
                                 signbit(im[k]) ? "-" : "+", b);
    }
    if (used + 1 < len) snprintf(buf + used, len - used, "]");
}

/* the closed loop A - b K: MBSS_NUM_OK when every eigenvalue has a negative real part */
static int lqr_closed_loop(int n, const double *A, const double *b, const double *K,
                           const char *who, char *why, size_t whylen)
{
    double Acl[KMAX], re[MBSS_NUM_MAXN], im[MBSS_NUM_MAXN];
    char list[MBSS_NUM_MAXN * 60];
    int i, j, stable = 1;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) Acl[i * n + j] = A[i * n + j] - b[i] * K[j];
    if (eig_core(n, Acl, re, im) != 0)
        return fail(why, whylen, MBSS_NUM_ENOCONV, "%s: the eigenvalues of the LQR closed loop "
                    "did not converge", who);
    for (i = 0; i < n; i++) stable &= re[i] < 0.0;
    if (stable) return MBSS_NUM_OK;
    fmt_complex_list(list, sizeof list, n, re, im);
    return fail(why, whylen, MBSS_NUM_ENOSOLUTION, "%s: the LQR closed loop is not stable "
                "(eigenvalues %s); expected (Q, A) detectable", who, list);
}

/* the relative CARE residual a solution must reach: 6e-16 at most on the FMUs' designs over
 * the sweep ranges, 2e-11 on random systems (tests/test_native_numerics.py); a solution left
 * above 1e-8 is an ill-posed problem, refused rather than returned */
#define CARE_TOL 1e-8

/* solve the CARE for a validated problem: balance the Hamiltonian's blocks by scaling Q and R
 * by the same factor (P scales with it, K does not); sign function and Newton-Kleinman, or
 * Newton-Kleinman from a stabilising gain when that leaves a residual or a loop it must not */
static int care_solve(int n, const double *A, const double *b, const double *Qs, double R,
                      const char *who, double *P, double *res, char *why, size_t whylen)
{
    double Qa[KMAX], Pa[KMAX], bb = 0.0, qn = normf(n * n, Qs), alpha = 1.0, r = 0.0;
    char num[40];
    int i;
    for (i = 0; i < n; i++) bb += b[i] * b[i];
    if (qn > 0.0) alpha = sqrt(qn) * sqrt(R) / sqrt(bb); /* no underflow of qn R */
    for (i = 0; i < n * n; i++) Qa[i] = Qs[i] / alpha;
    if (care_sign(n, A, b, Qa, R / alpha, Pa) != 0)
        return fail(why, whylen, MBSS_NUM_ENOSOLUTION, "%s: the Riccati equation has no "
                    "stabilising solution ((Q, A) must be detectable): the Hamiltonian has "
                    "eigenvalues on or too close to the imaginary axis", who);
    care_refine(n, A, b, Qa, R / alpha, Pa, &r);
    if (!(r <= CARE_TOL) || !stabilises(n, A, b, R / alpha, Pa)) {
        double Pk[KMAX], rk = 0.0;
        if (care_from_gain(n, A, b, Qa, R / alpha, Pk, &rk) == 0 && rk <= CARE_TOL &&
            stabilises(n, A, b, R / alpha, Pk))
            memcpy(Pa, Pk, sizeof Pk), r = rk;
    }
    if (!(r <= CARE_TOL)) {
        fmt_num(num, sizeof num, r);
        return fail(why, whylen, MBSS_NUM_ENOCONV, "%s: the Riccati solver did not converge "
                    "(relative residual %s, expected <= 1e-8)", who, num);
    }
    for (i = 0; i < n * n; i++) P[i] = alpha * Pa[i];
    *res = r;
    return MBSS_NUM_OK;
}

int mbss_lqr_care(int n, const double *A, const double *B, const double *Q, double R,
                  const char *q_names, const char *r_name, double *K, double *P, double *res,
                  char *why, size_t whylen)
{
    double Qs[KMAX], Ps[KMAX], Ks[MBSS_NUM_MAXN], r = 0.0;
    Names qn, rn;
    int rc, i, j;
    if (n < 1 || n > MBSS_NUM_MAXN || !A || !B || !Q || !K)
        return fail(why, whylen, MBSS_NUM_EARG, "mbss_lqr: expected 1 <= n <= %d and non-NULL "
                    "A, B, Q, K, got n = %d", MBSS_NUM_MAXN, n);
    if ((rc = require_finite(n * n, A, "A", why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = require_finite(n, B, "B", why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = parse_names(n, q_names, "Q", &qn, why, whylen)) != MBSS_NUM_OK) return rc;
    if ((rc = parse_names(1, r_name ? r_name : "Ru", "R", &rn, why, whylen)) != MBSS_NUM_OK)
        return rc;
    if ((rc = lqr_weights(n, Q, R, &qn, rn.name[0], Qs, why, whylen)) != MBSS_NUM_OK) return rc;
    rc = require_controllable(n, A, B, "A, B", "(A, B) is not controllable", why, whylen);
    if (rc != MBSS_NUM_OK) return rc;
    if ((rc = care_solve(n, A, B, Qs, R, qn.joined, Ps, &r, why, whylen)) != MBSS_NUM_OK)
        return rc;
    for (j = 0; j < n; j++) { /* K = R^-1 B' P */
        double s = 0.0;
        for (i = 0; i < n; i++) s += B[i] * Ps[i * n + j];
        Ks[j] = s / R;
    }
    rc = lqr_closed_loop(n, A, B, Ks, qn.joined, why, whylen);
    if (rc != MBSS_NUM_OK) return rc;
    memcpy(K, Ks, sizeof(double) * (size_t)n);
    if (P != NULL) memcpy(P, Ps, sizeof(double) * (size_t)(n * n));
    if (res != NULL) *res = r;
    return MBSS_NUM_OK;
}

int mbss_lqr(int n, const double *A, const double *B, const double *Q, double R,
             const char *q_names, const char *r_name, double *K, char *why, size_t whylen)
{
    return mbss_lqr_care(n, A, B, Q, R, q_names, r_name, K, NULL, NULL, why, whylen);
}
