/* mbss_plants.h: what the nonlinear and the linearised plant share (fmu_src/mbss_plant_core.py):
 * the parameter checks, magnet-face contact, the communication step of free flight and contact
 * phases.
 *
 * The ball moves freely while y > y_min. When it reaches the magnet face y = y_min it is held
 * there (v = 0, `contact` true, a warning logged) for as long as the magnet pulls harder than
 * gravity; the current keeps evolving with the gap frozen at y_min by the closed form of
 * i' = a i + b. Each plant supplies its free flight, that contact-phase ODE and the currents at
 * which the net force at the face points away from the magnet (the release interval).
 */
#ifndef MBSS_PLANTS_H
#define MBSS_PLANTS_H

#include "mbss_models.h"

typedef struct {
    /* advance x with e held for tau_max seconds or until y falls below y_min; *tau the time
       advanced, *hit 1 when stopped by the face (x then the last state with y >= y_min);
       MBSS_ERROR with the reason in why when the integration fails */
    MbssStatus (*free_flight)(void *data, double x[3], double e, double tau_max, double *tau,
                              int *hit, char *why, size_t whylen);
    /* (a, b) of the current's ODE i' = a i + b while the gap is y_min */
    void (*contact_ode)(const void *data, double e, double *a, double *b);
    /* [lo, hi]: the currents for which the net force at y_min is not toward the magnet */
    void (*release_interval)(const void *data, double *lo, double *hi);
} MbssPlantOps;

/* the parameters both plants check at the end of initialisation (PlantModel.initialise) */
typedef struct {
    double M, K, R, L, g, y_start, v_start, i_start, y_min, e, f_d;
} MbssPlantStart;

/* 0, or 1 with the reason in why: finite values, M..g > 0, y_min > 0, y_start >= y_min */
int mbss_plant_check(const MbssPlantStart *s, char *why, size_t whylen);

/* the state at the start: x = (y_start, v_start, i_start), in contact when the ball starts at
   the face with a current outside the release interval (then v = 0) */
void mbss_plant_start(const MbssPlantOps *ops, const void *data, const MbssPlantStart *s,
                      double x[3], int *contact);

/* the step [t, t + h] with e held: free flight and contact phases (PlantModel.step after its
   input checks); x and *contact updated only on success; MBSS_ERROR (reason logged) when the
   integration fails or the state becomes non-finite */
MbssStatus mbss_plant_step(const MbssPlantOps *ops, void *data, double y_min, double x[3],
                           int *contact, double e, double t, double h, MbssLogger *log);

/* the exact solution of i' = a i + b after tau seconds from i0 */
double mbss_hold_current(double i0, double a, double b, double tau);

/* bisect [0, tau_max] for the instant the gap falls to y_min (locate_contact): state_after(s)
   writes the free-flight state s seconds in (s > 0); returns the last instant found with the gap
   at or above y_min (to 1e-15 of tau_max) and its state in x_hit (x0 at 0) */
double mbss_locate_contact(void (*state_after)(void *ctx, double s, double x[3]), void *ctx,
                           const double x0[3], double tau_max, double y_min, double x_hit[3]);

#endif /* MBSS_PLANTS_H */
