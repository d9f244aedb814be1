/* ccm_intruder.c: the collision cone method against a moving obstacle (an intruder) as a
 * discrete step.
 *
 * Written by ccm_opt @VERSION@. The port of ccm_opt.sim.guidance.intruder: detection on the
 * intruder's estimated position, the collision-cone test in relative velocity, then at
 * detection the plan of plan_intruder (the scan of planning radii on both sides, the fixed
 * point of the passage point, the clearance bound by Hermite interpolation, the Illinois
 * refinement; the same constants and the same decisions) and the three arcs (or the sharp
 * turn) flown about the virtual obstacle at the passage point, whose signals end the regions
 * as the static law's do. The formulas (the maneuver geometry, the path's points, the cone
 * test, the switching signals, the command) are the generated functions of ccm_generated.c;
 * this file holds the sequence and the vector arithmetic, in the order ccm_opt evaluates it,
 * so that the library decides as ccm_opt does.
 */
#include <math.h>
#include <stddef.h>

#include "ccm.h"
#include "ccm_generated.h"

#define CCM_INTRUDER_MAGIC 0x43434d49UL /* "CCMI" */

/* The planner's constants (ccm_opt.sim.guidance.intruder). */
#define SCAN CCM_INTRUDER_SCAN
#define PER_REGION CCM_INTRUDER_PER_REGION
#define FIXED_POINT_TOL CCM_INTRUDER_FIXED_POINT_TOL
#define FIXED_POINT_MAX CCM_INTRUDER_FIXED_POINT_MAX

/* Work arrays of a generated function, its unread outputs NULL (not written). */
#define GEN_WORK(name)                                                                        \
    const casadi_real *arg[name##_SZ_ARG + 1];                                                \
    casadi_real *res[name##_SZ_RES + 1];                                                      \
    casadi_int iw[name##_SZ_IW + 1];                                                          \
    casadi_real w[name##_SZ_W + 1];                                                           \
    int slot_;                                                                                \
    for (slot_ = 0; slot_ < name##_SZ_RES + 1; ++slot_) {                                     \
        res[slot_] = NULL;                                                                    \
    }

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double norm3(const double a[3])
{
    return sqrt(dot3(a, a));
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static int finite3(const double a[3])
{
    return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

/* ---------------------------------------------------------------- generated formulas */

/* The collision cone in relative motion (ccm_opt.models.cone.collision_cone). */
static void collision_cone(const double rel[3], const double w_rel[3], double radius,
                           double *miss, double *t_close)
{
    GEN_WORK(ccm_gen_collision_cone)
    arg[0] = rel;
    arg[1] = w_rel;
    arg[2] = &radius;
    res[0] = miss;
    res[1] = t_close;
    ccm_gen_collision_cone(arg, res, iw, w, 0);
}

/* Durations, a_lat, R2 and ell of the three arcs (ccm_opt.models.geometry.maneuver). */
static void three_arcs(double speed, double dd, double r_sphere, double offset,
                       double duration[3], double a_lat[3], double *r2, double *ell)
{
    GEN_WORK(ccm_gen_maneuver)
    arg[0] = &speed;
    arg[1] = &dd;
    arg[2] = &r_sphere;
    arg[3] = &offset;
    res[3] = duration;
    res[4] = a_lat;
    res[5] = r2;
    res[8] = ell;
    ccm_gen_maneuver(arg, res, iw, w, 0);
}

/* alpha, ell and the durations of the sharp turn (ccm_opt.models.geometry.sharp_maneuver). */
static void sharp_turn(double speed, double dd, double r_sphere, double offset, double *alpha,
                       double *ell, double duration[3])
{
    GEN_WORK(ccm_gen_sharp_maneuver)
    arg[0] = &speed;
    arg[1] = &dd;
    arg[2] = &r_sphere;
    arg[3] = &offset;
    res[0] = alpha;
    res[2] = ell;
    res[4] = duration;
    ccm_gen_sharp_maneuver(arg, res, iw, w, 0);
}

/* A point of the planned path at the arc length s: its in-plane position (along the
 * commanded direction, along the avoidance direction) and turn angle
 * (ccm_opt.models.geometry.three_arc_point, sharp_turn_point). */
static void path_point(int sharp, double s, double dd, double r_sphere, double offset,
                       double xy[2], double *angle)
{
    if (sharp) {
        GEN_WORK(ccm_gen_sharp_turn_point)
        arg[0] = &s;
        arg[1] = &dd;
        arg[2] = &r_sphere;
        arg[3] = &offset;
        res[0] = xy;
        res[1] = angle;
        ccm_gen_sharp_turn_point(arg, res, iw, w, 0);
    } else {
        GEN_WORK(ccm_gen_three_arc_point)
        arg[0] = &s;
        arg[1] = &dd;
        arg[2] = &r_sphere;
        arg[3] = &offset;
        res[0] = xy;
        res[1] = angle;
        ccm_gen_three_arc_point(arg, res, iw, w, 0);
    }
}

static double turn_rate(double speed, double radius)
{
    double out = 0.0;
    GEN_WORK(ccm_gen_turn_rate)
    arg[0] = &speed;
    arg[1] = &radius;
    res[0] = &out;
    ccm_gen_turn_rate(arg, res, iw, w, 0);
    return out;
}

/* The range rate of a relative velocity (ccm_opt.models.kinematics.range_rate). */
static double range_rate(const double pos[3], const double vel[3], const double center[3])
{
    double out = 0.0;
    GEN_WORK(ccm_gen_range_rate)
    arg[0] = pos;
    arg[1] = vel;
    arg[2] = center;
    res[0] = &out;
    ccm_gen_range_rate(arg, res, iw, w, 0);
    return out;
}

static void rotate(const double vec[3], const double axis[3], double angle, double out[3])
{
    GEN_WORK(ccm_gen_rotate_about_axis)
    arg[0] = vec;
    arg[1] = axis;
    arg[2] = &angle;
    res[0] = out;
    ccm_gen_rotate_about_axis(arg, res, iw, w, 0);
}

static double angle_between(const double a[3], const double b[3])
{
    double out = 0.0;
    GEN_WORK(ccm_gen_angle_between)
    arg[0] = a;
    arg[1] = b;
    res[0] = &out;
    ccm_gen_angle_between(arg, res, iw, w, 0);
    return out;
}

/* The command omega x v (ccm_opt.sim.guidance.intruder.clocked_turn_command). */
static void turn_command(double t, const double vel[3], const double omega[3], double acc[3])
{
    double x[7] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    GEN_WORK(ccm_gen_clocked_turn_command)
    x[3] = vel[0];
    x[4] = vel[1];
    x[5] = vel[2];
    x[6] = t;
    arg[0] = x;
    arg[1] = omega;
    res[0] = acc;
    ccm_gen_clocked_turn_command(arg, res, iw, w, 0);
}

/* The switching signals (ccm_opt.sim.guidance.intruder.intruder_signals, a constant
 * velocity): in cruise of the intruder where it is estimated now (its centre at the clock's
 * 0, the clock at 0), in regions 1-3 of the virtual obstacle at rest. */
typedef struct {
    double detection, range_rate, path_offset, heading_offset;
} signals_t;

static signals_t intruder_signals(const ccm_intruder_state *s, double t, const double pos[3],
                                  const double vel[3], const double center[3],
                                  const double u[3])
{
    double x[7], q[14];
    signals_t out;
    int i, flying = s->region >= CCM_REGION_1 && s->region <= CCM_REGION_3;
    GEN_WORK(ccm_gen_intruder_signals_0)
    for (i = 0; i < 3; ++i) {
        x[i] = pos[i];
        x[3 + i] = vel[i];
        q[i] = flying ? s->passage_point[i] : center[i];
        q[3 + i] = flying ? 0.0 : u[i];
        q[7 + i] = s->params.path_origin[i];
        q[10 + i] = s->avoid_direction[i];
    }
    x[6] = flying ? t : 0.0;
    q[6] = s->params.detection_distance;
    if (s->region == CCM_REGION_3 && s->params.transition == CCM_TRANSITION_DISTANCE) {
        q[6] = s->rejoin_distance;
    }
    q[13] = s->region == CCM_REGION_2 ? s->ell : 0.0;
    arg[0] = x;
    arg[1] = q;
    res[0] = &out.detection;
    res[1] = &out.range_rate;
    res[2] = &out.path_offset;
    res[3] = &out.heading_offset;
    ccm_gen_intruder_signals_0(arg, res, iw, w, 0);
    return out;
}

/* ---------------------------------------------------------------- the planner */

/* One detection: the vehicle's state, the intruder's estimate, the plane's side. */
typedef struct {
    int sharp;
    double pos[3], vel[3], center[3], u[3];
    double speed, tangent[3], side[3], rs, a_max, closing;
} encounter_t;

/* A candidate plan about a virtual obstacle (the dict of ccm_opt's planner). */
typedef struct {
    int valid;
    double radius, turn, center[3], tau, distance;
    int a_ok;
} candidate_t;

/* The maneuver about a virtual centre c of a radius (None in ccm_opt: returns 0). */
typedef struct {
    double dd_eff, r_eff, h, duration[3], a_lat[3];
} geometry_t;

static int geometry(const encounter_t *e, const double c[3], double radius, const double n[3],
                    const double b[3], geometry_t *g)
{
    double rel[3], along, h, p, dist, miss;
    int i;
    for (i = 0; i < 3; ++i) {
        rel[i] = c[i] - e->pos[i];
    }
    along = dot3(rel, e->tangent);
    h = -dot3(rel, n);
    p = dot3(rel, b);
    dist = norm3(rel);
    miss = hypot(h, p);
    if (dist <= radius || along <= 0.0 || miss >= radius * (1.0 - CCM_TANGENT_TOL)) {
        return 0; /* the detection point inside, or the straight path clears it */
    }
    g->r_eff = sqrt(pow(radius, 2.0) - pow(p, 2.0));
    g->dd_eff = sqrt(fmax(pow(dist, 2.0) - pow(p, 2.0), 0.0));
    g->h = h;
    if (e->sharp) {
        double alpha, ell;
        sharp_turn(e->speed, g->dd_eff, g->r_eff, h, &alpha, &ell, g->duration);
        g->a_lat[0] = 0.0;
        g->a_lat[1] = pow(e->speed, 2.0) / g->r_eff;
        g->a_lat[2] = 0.0;
    } else {
        double r2, ell;
        three_arcs(e->speed, g->dd_eff, g->r_eff, h, g->duration, g->a_lat, &r2, &ell);
    }
    return 1;
}

/* Bound of |d^4 |r|^2 / dt^4| on one interval of a region turning at a_lat (Notes of
 * plan_intruder). */
static double snap_bound(const encounter_t *e, double f0, double f1, double dt, double a_lat)
{
    double v = e->speed, rho, d_hi;
    if (a_lat == 0.0) {
        return 0.0;
    }
    rho = pow(v, 2.0) / a_lat;
    d_hi = sqrt(fmax(f0, f1)) + 0.5 * e->closing * dt;
    return 2.0 * (d_hi * pow(v, 4.0) / pow(rho, 3.0) +
                  4.0 * e->closing * pow(v, 3.0) / pow(rho, 2.0) +
                  3.0 * pow(v, 4.0) / pow(rho, 2.0));
}

/* Lower bound of f on one interval from its ends' values and slopes and a bound of
 * |f''''|: the cubic Hermite interpolant's least value less snap D^4 / 384. */
static double hermite_lower(double t0, double t1, double fa, double fb, double fda, double fdb,
                            double snap)
{
    double dt = t1 - t0, d0 = fda * dt, d1 = fdb * dt;
    double b = d0, c = 3.0 * (fb - fa) - 2.0 * d0 - d1, d = 2.0 * (fa - fb) + d0 + d1;
    double best = fmin(fa, fb), disc = (2.0 * c) * (2.0 * c) - 12.0 * d * b, root;
    double roots[3];
    int have[3], k;
    root = sqrt(fmax(disc, 0.0));
    have[0] = have[1] = 6.0 * d != 0.0;
    have[2] = 2.0 * c != 0.0;
    roots[0] = have[0] ? (-2.0 * c + root) / (6.0 * d) : 0.0;
    roots[1] = have[1] ? (-2.0 * c - root) / (6.0 * d) : 0.0;
    roots[2] = have[2] ? -b / (2.0 * c) : 0.0;
    for (k = 0; k < 3; ++k) {
        double x = roots[k];
        if (have[k] && disc >= 0.0 && x > 0.0 && x < 1.0 && isfinite(x)) {
            /* powers as products, as ccm_opt's (its numpy power varies by machine) */
            double value = fa + b * x + c * (x * x) + d * (x * x * x);
            best = fmin(best, value);
        }
    }
    return best - snap * (dt * dt * dt * dt) / 384.0;
}

/* A lower bound of the least distance from the planned path to the predicted centre
 * (ccm_opt's _Encounter.least_distance): each region sampled at PER_REGION + 1 points, each
 * interval bounded by hermite_lower, the closest approach after the rejoin closed form. */
static double least_distance(const encounter_t *e, const geometry_t *g, const double n[3])
{
    double edges[4], lower = INFINITY, r_last[3], f_last = NAN;
    double prev_tau = 0.0, prev_f = 0.0, prev_fd = 0.0, v_rel[3], miss, t_close, after;
    int k, i, j, first = 1, nan_seen = 0;
    edges[0] = 0.0;
    edges[1] = edges[0] + g->duration[0];
    edges[2] = edges[1] + g->duration[1];
    edges[3] = edges[2] + g->duration[2];
    for (k = 0; k < 3; ++k) {
        const double start = edges[k], stop = edges[k + 1];
        const double delta = stop - start, step = delta / PER_REGION;
        const double lo = e->speed * start, hi = e->speed * stop;
        for (i = 0; i <= PER_REGION; ++i) {
            double tau, s, xy[2], angle, x[3], xdot[3], r[3], udiff[3], f, fd;
            /* numpy.linspace's samples */
            if (step == 0.0) {
                tau = (double)i / PER_REGION * delta + start;
            } else {
                tau = (double)i * step + start;
            }
            if (i == PER_REGION) {
                tau = stop;
            }
            /* each region's ends taken just inside it: the sharp turn jumps its heading */
            s = fmin(fmax(e->speed * tau, lo * (1.0 + 1e-15)), hi * (1.0 - 1e-15));
            path_point(e->sharp, s, g->dd_eff, g->r_eff, g->h, xy, &angle);
            for (j = 0; j < 3; ++j) {
                x[j] = e->pos[j] + xy[0] * e->tangent[j] + xy[1] * n[j];
                xdot[j] = e->speed * (cos(angle) * e->tangent[j] + sin(angle) * n[j]);
                r[j] = e->center[j] + tau * e->u[j] - x[j];
                udiff[j] = e->u[j] - xdot[j];
            }
            f = dot3(r, r);
            fd = 2.0 * dot3(r, udiff);
            if (!first) {
                /* the interval from the previous sample: within a region, or of no width
                 * between two regions, bounded by its ends alone */
                double snap = 0.0, bound;
                if (i > 0) {
                    snap = snap_bound(e, prev_f, f, tau - prev_tau, g->a_lat[k]);
                }
                bound = hermite_lower(prev_tau, tau, prev_f, f, prev_fd, fd, snap);
                if (isnan(bound)) {
                    nan_seen = 1;
                }
                lower = fmin(lower, bound);
            }
            first = 0;
            prev_tau = tau;
            prev_f = f;
            prev_fd = fd;
            for (j = 0; j < 3; ++j) {
                r_last[j] = r[j];
            }
            f_last = f;
        }
    }
    if (nan_seen) {
        lower = NAN;
    }
    for (j = 0; j < 3; ++j) {
        v_rel[j] = e->tangent[j] * e->speed - e->u[j];
    }
    collision_cone(r_last, v_rel, e->rs, &miss, &t_close);
    after = t_close > 0.0 ? pow(miss, 2.0) : f_last;
    if (isnan(lower)) {
        return NAN; /* as min(nan, after) in ccm_opt */
    }
    return sqrt(fmax(after < lower ? after : lower, 0.0));
}

/* The plan about the fixed point c_p = c(t_p) at this radius and side, the iteration
 * started from the relative closest approach, or from start's passage point. */
static candidate_t candidate(const encounter_t *e, double radius, double turn,
                             const candidate_t *start)
{
    candidate_t out;
    geometry_t g;
    double n[3], b[3], c[3], rel[3], scale, tau = 0.0;
    int i, it;
    out.valid = 0;
    for (i = 0; i < 3; ++i) {
        n[i] = turn * e->side[i];
    }
    cross3(e->tangent, n, b);
    if (start == NULL) {
        double w_rel[3], miss, t_close;
        for (i = 0; i < 3; ++i) {
            rel[i] = e->center[i] - e->pos[i];
            w_rel[i] = e->vel[i] - e->u[i];
        }
        collision_cone(rel, w_rel, e->rs, &miss, &t_close);
        for (i = 0; i < 3; ++i) {
            c[i] = e->center[i] + e->u[i] * fmax(t_close, 0.0);
        }
    } else {
        for (i = 0; i < 3; ++i) {
            c[i] = start->center[i];
        }
    }
    for (i = 0; i < 3; ++i) {
        rel[i] = e->center[i] - e->pos[i];
    }
    scale = norm3(rel) + radius;
    for (it = 0; it < FIXED_POINT_MAX; ++it) {
        double c_new[3], diff[3], step;
        if (!geometry(e, c, radius, n, b, &g)) {
            return out;
        }
        tau = g.duration[0] + 0.5 * g.duration[1];
        for (i = 0; i < 3; ++i) {
            c_new[i] = e->center[i] + e->u[i] * tau;
            diff[i] = c_new[i] - c[i];
        }
        step = norm3(diff);
        for (i = 0; i < 3; ++i) {
            c[i] = c_new[i];
        }
        if (step <= FIXED_POINT_TOL * scale) {
            break;
        }
    }
    if (!geometry(e, c, radius, n, b, &g)) {
        return out;
    }
    out.valid = 1;
    out.radius = radius;
    out.turn = turn;
    for (i = 0; i < 3; ++i) {
        out.center[i] = c[i];
    }
    out.tau = tau;
    out.distance = least_distance(e, &g, n);
    out.a_ok = fmax(fmax(g.a_lat[0], g.a_lat[1]), g.a_lat[2]) <= e->a_max * (1.0 + 1e-9);
    if (isnan(g.a_lat[0]) || isnan(g.a_lat[1]) || isnan(g.a_lat[2])) {
        out.a_ok = 0;
    }
    return out;
}

/* Whether a candidate keeps r_sphere within a_max. */
static int keeps(const encounter_t *e, const candidate_t *c)
{
    return c->valid && c->a_ok && c->distance >= e->rs;
}

/* Within a_max first, then the larger separation. */
static int better(const candidate_t *a, const candidate_t *b)
{
    if (a->a_ok != b->a_ok) {
        return a->a_ok > b->a_ok;
    }
    return a->distance > b->distance;
}

/* The static law's side: away from the centre's side along the plane's side. */
static double default_turn(const encounter_t *e)
{
    double rel[3], lateral;
    int i;
    for (i = 0; i < 3; ++i) {
        rel[i] = e->center[i] - e->pos[i];
    }
    lateral = dot3(rel, e->side);
    return lateral != 0.0 ? -copysign(1.0, lateral) : 1.0;
}

/* The boundary between a failing and a passing radius, to 1e-9 r_sphere: the passing end
 * (Illinois regula falsi while the failing end is within a_max, bisection otherwise). */
static candidate_t refine(const encounter_t *e, candidate_t lo, candidate_t hi)
{
    double g_lo = lo.distance - e->rs, g_hi = hi.distance - e->rs;
    int side = 0;
    while (hi.radius - lo.radius > 1e-9 * e->rs) {
        double width = hi.radius - lo.radius, radius = 0.5 * (lo.radius + hi.radius);
        candidate_t mid;
        if (lo.a_ok && g_hi > g_lo) {
            radius = lo.radius + width * (-g_lo) / (g_hi - g_lo);
            radius = fmin(fmax(radius, lo.radius + 1e-3 * width), hi.radius - 1e-3 * width);
        }
        mid = candidate(e, radius, hi.turn, &hi);
        if (!mid.valid) {
            return hi;
        }
        if (keeps(e, &mid)) {
            hi = mid;
            g_hi = mid.distance - e->rs;
            g_lo = side == 1 ? g_lo / 2.0 : g_lo;
            side = 1;
        } else {
            lo = mid;
            g_lo = mid.distance - e->rs;
            g_hi = side == -1 ? g_hi / 2.0 : g_hi;
            side = -1;
        }
    }
    return hi;
}

/* The smallest feasible planning radius over both sides (*good), and the best infeasible
 * candidate (*bad); valid flags say which were found. */
static void search(const encounter_t *e, candidate_t *good, candidate_t *bad)
{
    static const double turns[2] = {1.0, -1.0};
    double rel[3], top, pref = default_turn(e);
    candidate_t found[2];
    int n_found = 0, i, k, side;
    for (i = 0; i < 3; ++i) {
        rel[i] = e->center[i] - e->pos[i];
    }
    top = norm3(rel);
    bad->valid = 0;
    for (side = 0; side < 2; ++side) {
        candidate_t prev;
        prev.valid = 0;
        for (k = 0; k < SCAN; ++k) {
            double frac = (double)k / SCAN;
            double radius = e->rs + (top - e->rs) * (frac * frac);
            candidate_t cand = candidate(e, radius, turns[side], NULL);
            if (!cand.valid) {
                prev.valid = 0;
                continue;
            }
            if (keeps(e, &cand)) {
                found[n_found++] = prev.valid ? refine(e, prev, cand) : cand;
                break;
            }
            if (!bad->valid || better(&cand, bad)) {
                *bad = cand;
            }
            prev = cand;
        }
    }
    good->valid = 0;
    for (i = 0; i < n_found; ++i) {
        /* the least radius; on a tie the static law's side */
        if (!good->valid || found[i].radius < good->radius ||
            (found[i].radius == good->radius &&
             -found[i].turn * pref < -good->turn * pref)) {
            *good = found[i];
        }
    }
}

/* The three arcs (or the sharp turn) about a sphere of a centre and radius with the
 * avoidance direction n (ccm_opt.sim.guidance.planar.plan_about with a forced side):
 * 1 when flown (region 1 begins), 0 when Eq. 4.8 has no finite arcs. */
static int fly_about(ccm_intruder_state *s, const encounter_t *e, const double center[3],
                     double radius, const double n[3])
{
    static const double curvature_signs[3] = {1.0, -1.0, 1.0};
    static const double sharp_signs[3] = {0.0, -1.0, 0.0}; /* regions 1 and 3 straight */
    const double *signs = e->sharp ? sharp_signs : curvature_signs;
    double b[3], rel[3], h, p, dist, r_eff, dd_eff, rates[3], r2 = NAN, ell = 0.0;
    double alpha = NAN, duration[3], a_lat[3];
    int i, k;
    cross3(e->tangent, n, b);
    for (i = 0; i < 3; ++i) {
        rel[i] = center[i] - e->pos[i];
    }
    dist = norm3(rel);
    h = -dot3(rel, n);
    p = dot3(rel, b);
    if (fabs(p) >= radius) {
        return 0; /* the sphere does not reach the maneuver's plane */
    }
    r_eff = sqrt(pow(radius, 2.0) - pow(p, 2.0));
    dd_eff = sqrt(fmax(pow(dist, 2.0) - pow(p, 2.0), 0.0));
    if (!(dd_eff > r_eff)) {
        return 0;
    }
    if (e->sharp) {
        sharp_turn(e->speed, dd_eff, r_eff, h, &alpha, &ell, duration);
        rates[0] = 0.0;
        rates[1] = turn_rate(e->speed, r_eff);
        rates[2] = 0.0;
    } else {
        three_arcs(e->speed, dd_eff, r_eff, h, duration, a_lat, &r2, &ell);
        rates[0] = turn_rate(e->speed, r2);
        rates[1] = turn_rate(e->speed, r_eff);
        rates[2] = rates[0];
    }
    if (!(isfinite(rates[0]) && isfinite(rates[1]) && isfinite(ell)) ||
        (e->sharp && !isfinite(alpha))) {
        return 0;
    }
    for (i = 0; i < 3; ++i) {
        s->avoid_direction[i] = n[i];
        s->normal[i] = b[i];
        s->passage_point[i] = center[i];
    }
    for (k = 0; k < 3; ++k) {
        for (i = 0; i < 3; ++i) {
            s->turn_rate[k][i] = signs[k] * rates[k] * b[i] + 0.0;
        }
    }
    s->planning_radius = radius;
    s->r2 = r2;
    s->alpha = alpha;
    s->r_effective = r_eff;
    s->ell = ell;
    for (i = 0; i < 3; ++i) {
        rel[i] = center[i] - s->detection_point[i];
    }
    s->rejoin_distance = norm3(rel);
    s->region = CCM_REGION_1;
    return 1;
}

/* The plan at detection (ccm_opt.sim.guidance.intruder.plan_intruder). */
static void plan(ccm_intruder_state *s, double t, const double pos[3], const double vel[3],
                 const double center[3], const double u[3])
{
    encounter_t e;
    candidate_t good, bad;
    const candidate_t *chosen = NULL;
    double rel[3], w_rel[3], miss, t_close, along_side, side_norm, n[3];
    int i, moving;
    e.sharp = s->params.maneuver == CCM_MANEUVER_SHARP;
    e.speed = norm3(vel);
    for (i = 0; i < 3; ++i) {
        e.pos[i] = pos[i];
        e.vel[i] = vel[i];
        e.center[i] = center[i];
        e.u[i] = u[i];
        e.tangent[i] = vel[i] / e.speed;
    }
    along_side = dot3(s->params.side, e.tangent);
    for (i = 0; i < 3; ++i) {
        e.side[i] = s->params.side[i] - e.tangent[i] * along_side;
    }
    side_norm = norm3(e.side);
    s->decided = 1;
    s->detection_time = t;
    for (i = 0; i < 3; ++i) {
        s->detection_point[i] = pos[i];
        s->tangent[i] = e.tangent[i];
        rel[i] = center[i] - pos[i];
        w_rel[i] = vel[i] - u[i];
    }
    s->detection_range = norm3(rel);
    collision_cone(rel, w_rel, s->params.r_sphere, &miss, &t_close);
    s->miss_distance = miss;
    if (!(t_close > 0.0 && miss < s->params.r_sphere * (1.0 - CCM_TANGENT_TOL))) {
        return; /* the relative motion clears the sphere: fly on */
    }
    if (!(side_norm > 1e-6)) {
        s->status = CCM_CANNOT_AVOID; /* the velocity along params.side: no plane */
        return;
    }
    for (i = 0; i < 3; ++i) {
        e.side[i] /= side_norm;
    }
    e.rs = s->params.r_sphere;
    e.a_max = s->params.a_max;
    e.closing = e.speed + norm3(u);
    moving = u[0] != 0.0 || u[1] != 0.0 || u[2] != 0.0;
    bad.valid = 0;
    if (!moving) {
        /* at rest: the thesis's geometry keeps r_sphere exactly (region 2) */
        good = candidate(&e, e.rs, default_turn(&e), NULL);
        good.distance = e.rs;
    } else {
        search(&e, &good, &bad);
    }
    if (good.valid) {
        chosen = &good;
    } else if (bad.valid) {
        chosen = &bad;
    }
    s->feasible = good.valid;
    if (chosen == NULL) {
        /* no virtual obstacle has a geometry: the static geometry about where it is now */
        double lateral = dot3(rel, e.side);
        for (i = 0; i < 3; ++i) {
            if (fabs(lateral) > CCM_ON_PATH_TOL * s->detection_range) {
                n[i] = -copysign(1.0, lateral) * e.side[i];
            } else {
                n[i] = s->params.turn < 0 ? -e.side[i] : e.side[i];
            }
        }
        s->passage_time = t;
        s->predicted_distance = NAN;
        if (!fly_about(s, &e, center, e.rs, n)) {
            s->status = CCM_CANNOT_AVOID;
            return;
        }
        {
            geometry_t g;
            double b[3];
            cross3(e.tangent, n, b);
            g.h = -dot3(rel, n);
            g.r_eff = s->r_effective;
            g.dd_eff = sqrt(fmax(pow(s->detection_range, 2.0) - pow(dot3(rel, b), 2.0), 0.0));
            if (e.sharp) {
                double alpha, ell;
                sharp_turn(e.speed, g.dd_eff, g.r_eff, g.h, &alpha, &ell, g.duration);
                g.a_lat[0] = 0.0;
                g.a_lat[1] = pow(e.speed, 2.0) / g.r_eff;
                g.a_lat[2] = 0.0;
            } else {
                double r2, ell;
                three_arcs(e.speed, g.dd_eff, g.r_eff, g.h, g.duration, g.a_lat, &r2, &ell);
            }
            s->predicted_distance = least_distance(&e, &g, n);
        }
        s->status = CCM_CANNOT_KEEP_SPHERE;
        return;
    }
    for (i = 0; i < 3; ++i) {
        n[i] = chosen->turn * e.side[i];
    }
    if (!fly_about(s, &e, chosen->center, chosen->radius, n)) {
        s->status = CCM_CANNOT_AVOID;
        return;
    }
    s->passage_time = t + chosen->tau;
    s->predicted_distance = chosen->distance;
    if (!good.valid) {
        s->status = CCM_CANNOT_KEEP_SPHERE; /* the best plan is flown all the same */
    }
}

/* ---------------------------------------------------------------- the law */

int ccm_intruder_init(ccm_intruder_state *state, const ccm_intruder_params *params)
{
    ccm_intruder_state s;
    double side_norm;
    int i, k;
    if (state == NULL || params == NULL) {
        return CCM_ERR_NULL;
    }
    if (!isfinite(params->r_sphere) || !isfinite(params->detection_distance) ||
        !finite3(params->path_origin) || !finite3(params->side) ||
        !isfinite(params->a_max) || !isfinite(params->speed_min)) {
        return CCM_ERR_NONFINITE;
    }
    side_norm = norm3(params->side);
    if (!(params->r_sphere > 0.0) || !(params->speed_min > 0.0) || !(params->a_max > 0.0) ||
        (params->turn != 1 && params->turn != -1) || !(fabs(side_norm - 1.0) <= 1e-9) ||
        (params->maneuver != CCM_MANEUVER_CURVATURE && params->maneuver != CCM_MANEUVER_SHARP) ||
        (params->transition != CCM_TRANSITION_HEADING &&
         params->transition != CCM_TRANSITION_DISTANCE)) {
        return CCM_ERR_RANGE;
    }
    if (!(params->detection_distance > params->r_sphere)) {
        return CCM_ERR_DETECTION;
    }
    s.magic = CCM_INTRUDER_MAGIC;
    s.params = *params;
    s.steps = 0;
    s.region = CCM_REGION_CRUISE;
    s.decided = 0;
    s.status = CCM_OK;
    s.feasible = 0;
    s.detection_time = NAN;
    s.detection_range = NAN;
    s.miss_distance = NAN;
    s.planning_radius = NAN;
    s.passage_time = NAN;
    s.predicted_distance = NAN;
    s.rejoin_distance = NAN;
    s.r2 = NAN;
    s.alpha = NAN;
    s.r_effective = NAN;
    s.ell = 0.0;
    for (i = 0; i < 3; ++i) {
        s.detection_point[i] = NAN;
        s.passage_point[i] = NAN;
        s.tangent[i] = 0.0;
        s.avoid_direction[i] = 0.0;
        s.normal[i] = 0.0;
        for (k = 0; k < 3; ++k) {
            s.turn_rate[k][i] = 0.0;
        }
    }
    *state = s;
    return CCM_OK;
}

int ccm_intruder_step(ccm_intruder_state *state, double t, const double own_position[3],
                      const double own_velocity[3], const double intruder_position[3],
                      const double intruder_velocity[3], ccm_command *command)
{
    ccm_intruder_state s;
    ccm_command out;
    signals_t g;
    double velocity[3], jump = 0.0;
    int i, reset = 0, turning;
    if (state == NULL || own_position == NULL || own_velocity == NULL ||
        intruder_position == NULL || intruder_velocity == NULL || command == NULL) {
        return CCM_ERR_NULL;
    }
    if (state->magic != CCM_INTRUDER_MAGIC || state->region < CCM_REGION_CRUISE ||
        state->region > CCM_REGION_REJOINED) {
        return CCM_ERR_STATE;
    }
    if (!isfinite(t) || !finite3(own_position) || !finite3(own_velocity) ||
        !finite3(intruder_position) || !finite3(intruder_velocity)) {
        return CCM_ERR_NONFINITE;
    }
    if (!(norm3(own_velocity) >= state->params.speed_min)) {
        return CCM_ERR_SPEED;
    }
    s = *state;
    g = intruder_signals(&s, t, own_position, own_velocity, intruder_position,
                         intruder_velocity);
    for (i = 0; i < 3; ++i) {
        velocity[i] = own_velocity[i];
    }
    switch (s.region) {
    case CCM_REGION_CRUISE:
        if (!s.decided) {
            int detected;
            if (s.steps == 0) {
                /* a start on or inside the detection sphere, closing on the intruder */
                double rel[3], w_rel[3];
                for (i = 0; i < 3; ++i) {
                    rel[i] = own_position[i] - intruder_position[i];
                    w_rel[i] = own_velocity[i] - intruder_velocity[i];
                }
                detected = norm3(rel) <= s.params.detection_distance *
                                             (1.0 + CCM_DETECTION_RTOL) &&
                           range_rate(own_position, w_rel, intruder_position) < 0.0;
            } else {
                detected = -g.detection >= 0.0; /* within dd of where it is now */
            }
            if (detected) {
                plan(&s, t, own_position, own_velocity, intruder_position, intruder_velocity);
            }
            if (s.region == CCM_REGION_1 && s.params.maneuver == CCM_MANEUVER_SHARP &&
                s.alpha != 0.0) {
                /* Eq. 4.1: the velocity jumps by alpha onto the tangent of the circle */
                jump = s.alpha;
                rotate(own_velocity, s.normal, jump, velocity);
                reset = 1;
            }
        }
        break;
    case CCM_REGION_1: /* the tangent point of the virtual obstacle */
        if (g.range_rate >= 0.0) {
            s.region = CCM_REGION_2;
        }
        break;
    case CCM_REGION_2: /* off its avoidance circle */
        if (-g.path_offset >= 0.0) {
            s.region = CCM_REGION_3;
        }
        break;
    case CCM_REGION_3:
        if (s.params.transition == CCM_TRANSITION_DISTANCE) {
            /* as far from the virtual obstacle as the detection point: settled */
            if (g.detection >= 0.0) {
                double speed = norm3(own_velocity);
                double angle = angle_between(own_velocity, s.tangent);
                jump = -copysign(angle, dot3(own_velocity, s.avoid_direction)) + 0.0;
                for (i = 0; i < 3; ++i) {
                    velocity[i] = speed * s.tangent[i];
                }
                reset = 1;
                s.region = CCM_REGION_REJOINED;
            }
        } else if (s.params.maneuver == CCM_MANEUVER_SHARP) {
            if (-g.path_offset >= 0.0) {
                jump = -atan2(dot3(own_velocity, s.avoid_direction),
                              dot3(own_velocity, s.tangent));
                rotate(own_velocity, s.normal, jump, velocity);
                reset = 1;
                s.region = CCM_REGION_REJOINED;
            }
        } else if (g.heading_offset >= 0.0) {
            s.region = CCM_REGION_REJOINED;
        }
        break;
    default:
        break;
    }
    s.steps += 1;
    turning = s.region >= CCM_REGION_1 && s.region <= CCM_REGION_3;
    for (i = 0; i < 3; ++i) {
        out.turn_rate[i] = turning ? s.turn_rate[s.region - 1][i] : 0.0;
    }
    turn_command(t, velocity, out.turn_rate, out.acceleration);
    out.region = s.region;
    out.velocity_reset = reset;
    out.velocity_jump = jump;
    for (i = 0; i < 3; ++i) {
        out.velocity[i] = velocity[i];
    }
    *state = s;
    *command = out;
    return s.status;
}
