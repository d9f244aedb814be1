/* ccm_sizing.c: the radius sizing for a static obstacle (thesis Sec. 6.4.1).
 *
 * Written by ccm_opt @VERSION@. The bounds (Eqs. 6.9-6.13) and R2 (Eq. 4.8) are the
 * generated functions ccm_gen_radius_bounds and ccm_gen_r2; this file checks the case,
 * finds the lagged obstacle bound (a safeguarded Newton iteration, fixed at most
 * CCM_SIZING_MAX_ITER steps) and clips the objective's stationary point to the bounds.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>

#include "ccm.h"
#include "ccm_generated.h"

/* A number in [CCM_INPUT_MIN, CCM_INPUT_MAX], or 0 where allowed. */
static int in_range(double x, int allow_zero)
{
    if (allow_zero && x == 0.0) {
        return 1;
    }
    return x >= CCM_INPUT_MIN && x <= CCM_INPUT_MAX;
}

/* The root x of x (1 - kappa / (1 + x^2)) = rho, 0 <= kappa < 1, rho >= 0: the lagged
 * obstacle bound over dd. The root lies in [rho, rho + kappa / 2], a bracket each iterate
 * narrows; a Newton step leaving it is replaced by bisection. */
static double lagged_root(double rho, double kappa, int *iterations, int *converged)
{
    const double eps = DBL_EPSILON;
    double lo = rho;
    double hi = rho + 0.5 * kappa;
    double x = rho * (1.0 + rho * rho) / (1.0 + rho * rho - kappa);
    int k;
    x = fmin(fmax(x, lo), hi);
    *converged = 0;
    *iterations = 0;
    for (k = 0; k < CCM_SIZING_MAX_ITER; ++k) {
        double s = 1.0 + x * x;
        double phi = x - kappa * x / s - rho;
        double dphi = 1.0 - kappa * (1.0 - x * x) / (s * s);
        double next;
        int done;
        if (phi <= 0.0) {
            lo = x;
        }
        if (phi >= 0.0) {
            hi = x;
        }
        next = x - phi / dphi;
        if (!(next >= lo && next <= hi)) {
            next = 0.5 * (lo + hi);
        }
        done = fabs(next - x) <= 4.0 * eps * fabs(x);
        x = next;
        *iterations = k + 1;
        if (done) {
            *converged = 1;
            break;
        }
    }
    return x;
}

static void radius_bounds(double v, double dd, double ro, double a_max, double *r_min,
                          double *r_max)
{
    const casadi_real *arg[ccm_gen_radius_bounds_SZ_ARG + 1];
    casadi_real *res[ccm_gen_radius_bounds_SZ_RES + 1];
    casadi_int iw[ccm_gen_radius_bounds_SZ_IW + 1];
    casadi_real w[ccm_gen_radius_bounds_SZ_W + 1];
    casadi_real low_region2, high_region13;
    arg[0] = &v;
    arg[1] = &dd;
    arg[2] = &ro;
    arg[3] = &a_max;
    res[0] = r_min;
    res[1] = r_max;
    res[2] = &low_region2;
    res[3] = &high_region13;
    ccm_gen_radius_bounds(arg, res, iw, w, 0);
}

static double r2_of(double dd, double r_sphere)
{
    const casadi_real *arg[ccm_gen_r2_SZ_ARG + 1];
    casadi_real *res[ccm_gen_r2_SZ_RES + 1];
    casadi_int iw[ccm_gen_r2_SZ_IW + 1];
    casadi_real w[ccm_gen_r2_SZ_W + 1];
    const double offset = 0.0;
    double out = 0.0;
    arg[0] = &dd;
    arg[1] = &r_sphere;
    arg[2] = &offset;
    res[0] = &out;
    ccm_gen_r2(arg, res, iw, w, 0);
    return out;
}

int ccm_size_radius(const ccm_sizing_case *sizing_case, ccm_sizing_result *result)
{
    ccm_sizing_result out;
    double v, dd, ro, a_max, lead, bound, r_min, r_max, stationary, tol;
    int at_lo, at_hi;
    if (sizing_case == NULL || result == NULL) {
        return CCM_ERR_NULL;
    }
    v = sizing_case->speed;
    dd = sizing_case->detection_distance;
    ro = sizing_case->obstacle_radius;
    a_max = sizing_case->a_max;
    lead = sizing_case->lead;
    if (!isfinite(v) || !isfinite(dd) || !isfinite(ro) || !isfinite(a_max) ||
        !isfinite(lead)) {
        return CCM_ERR_NONFINITE;
    }
    if (!in_range(v, 0) || !in_range(dd, 0) || !in_range(ro, 1) || !in_range(a_max, 0) ||
        !in_range(lead, 1)) {
        return CCM_ERR_RANGE;
    }
    if (sizing_case->objective != CCM_OBJECTIVE_THESIS &&
        sizing_case->objective != CCM_OBJECTIVE_ENERGY) {
        return CCM_ERR_RANGE;
    }
    if (!(dd > ro)) {
        return CCM_ERR_DETECTION;
    }
    out.converged = 1;
    out.iterations = 0;
    bound = ro;
    if (!(2.0 * v * lead < dd)) {
        /* the lag's first-order loss is not small against the geometry: no bound */
        bound = NAN;
    } else if (lead > 0.0) {
        double x = lagged_root(ro / dd, 2.0 * v * lead / dd, &out.iterations, &out.converged);
        bound = fmax(x * dd, ro); /* the root is never below the obstacle radius */
    }
    radius_bounds(v, dd, isnan(bound) ? ro : bound, a_max, &r_min, &r_max);
    if (isnan(bound)) {
        r_min = NAN;
    }
    out.obstacle_bound = bound;
    out.r_min = r_min;
    out.r_max = r_max;
    if (!(r_min <= r_max)) {
        out.r_sphere = NAN;
        out.r2 = NAN;
        out.active = CCM_ACTIVE_INFEASIBLE;
        *result = out;
        return CCM_INFEASIBLE;
    }
    stationary = sizing_case->objective == CCM_OBJECTIVE_THESIS ? CCM_THESIS_RATIO * dd : 0.0;
    out.r_sphere = fmin(fmax(stationary, r_min), r_max);
    out.r2 = r2_of(dd, out.r_sphere);
    /* as ccm_opt reports it: a bound within 1e-7 dd is active; when both are, the one
     * whose multiplier holds the radius (the upper one only if the cost falls there) */
    tol = 1e-7 * dd;
    at_lo = fabs(out.r_sphere - r_min) <= tol;
    at_hi = fabs(out.r_sphere - r_max) <= tol;
    if (at_lo && at_hi) {
        at_lo = !(stationary > r_max && out.r_sphere > r_min);
    }
    out.active = at_lo ? CCM_ACTIVE_LOWER : (at_hi ? CCM_ACTIVE_UPPER : CCM_ACTIVE_INTERIOR);
    *result = out;
    return out.converged ? CCM_OK : CCM_NOT_CONVERGED;
}
