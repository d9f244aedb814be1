/* ccm_planar.c: the planar reactive law of the collision cone method as a discrete step.
 *
 * Written by ccm_opt @VERSION@. A state machine over the regions of Fig. 10, driven by
 * the measured state (Sec. 4.2): the switching signals, the cone test, the three-arc
 * geometry (Eq. 4.8 and its off-path form, Eqs. 4.17-4.19), the sharp turn's (Eq. 4.1),
 * the rotation of a velocity about the plane normal, the angle between two vectors and the
 * command omega x v are the generated functions of ccm_generated.c; this file holds the
 * sequence and the vector arithmetic that places the maneuver's plane, as
 * ccm_opt.sim.guidance.planar does.
 */
#include <math.h>
#include <stddef.h>

#include "ccm.h"
#include "ccm_generated.h"

#define CCM_MAGIC 0x43434d31UL /* "CCM1" */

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

/* The dd slot of the signals' parameters: the distance of detection in region 3 under the
 * distance rule (its end, ccm_opt.sim.guidance.base.distance_transition), else dd. */
static double detection_threshold(const ccm_law_state *s)
{
    if (s->region == CCM_REGION_3 && s->params.transition == CCM_TRANSITION_DISTANCE) {
        return s->detection_range;
    }
    return s->params.detection_distance;
}

/* The switching signals of ccm_opt.sim.guidance.planar.planar_signals. */
typedef struct {
    double detection, range_rate, path_offset, heading_offset;
} signals_t;

/* The state and the parameters of the planar signals (PLANAR_PARAMETERS' layout). */
static void signal_inputs(const ccm_law_state *s, const double pos[3], const double vel[3],
                          const double center[3], double x[6], double q[11])
{
    int i;
    for (i = 0; i < 3; ++i) {
        x[i] = pos[i];
        x[3 + i] = vel[i];
        q[i] = center[i];
        q[4 + i] = s->params.path_origin[i];
        q[7 + i] = s->avoid_direction[i];
    }
    q[3] = detection_threshold(s);
    q[10] = s->region == CCM_REGION_2 ? s->ell : 0.0;
}

static signals_t planar_signals(const ccm_law_state *s, const double pos[3],
                                const double vel[3], const double center[3])
{
    const casadi_real *arg[ccm_gen_planar_signals_SZ_ARG + 1];
    casadi_real *res[ccm_gen_planar_signals_SZ_RES + 1];
    casadi_int iw[ccm_gen_planar_signals_SZ_IW + 1];
    casadi_real w[ccm_gen_planar_signals_SZ_W + 1];
    double x[6], q[11];
    signals_t out;
    signal_inputs(s, pos, vel, center, x, q);
    arg[0] = x;
    arg[1] = q;
    res[0] = &out.detection;
    res[1] = &out.range_rate;
    res[2] = &out.path_offset;
    res[3] = &out.heading_offset;
    ccm_gen_planar_signals(arg, res, iw, w, 0);
    return out;
}

/* The signals' time derivatives along the flight, from the measured acceleration
 * (ccm_opt.export.c_library.planar_signal_rates). */
static signals_t planar_signal_rates(const ccm_law_state *s, const double pos[3],
                                     const double vel[3], const double acc[3],
                                     const double center[3])
{
    const casadi_real *arg[ccm_gen_planar_signal_rates_SZ_ARG + 1];
    casadi_real *res[ccm_gen_planar_signal_rates_SZ_RES + 1];
    casadi_int iw[ccm_gen_planar_signal_rates_SZ_IW + 1];
    casadi_real w[ccm_gen_planar_signal_rates_SZ_W + 1];
    double x[6], q[11];
    signals_t out;
    signal_inputs(s, pos, vel, center, x, q);
    arg[0] = x;
    arg[1] = q;
    arg[2] = acc;
    res[0] = &out.detection;
    res[1] = &out.range_rate;
    res[2] = &out.path_offset;
    res[3] = &out.heading_offset;
    ccm_gen_planar_signal_rates(arg, res, iw, w, 0);
    return out;
}

/* The collision-cone test of the straight flight (ccm_opt.sim.guidance.base.collision_course). */
static int collision_course(const double pos[3], const double vel[3], const double center[3],
                            double r_sphere)
{
    const casadi_real *arg[ccm_gen_cone_angles_SZ_ARG + 1];
    casadi_real *res[ccm_gen_cone_angles_SZ_RES + 1];
    casadi_int iw[ccm_gen_cone_angles_SZ_IW + 1];
    casadi_real w[ccm_gen_cone_angles_SZ_W + 1];
    double half_angle, bearing, miss, t_close;
    arg[0] = pos;
    arg[1] = vel;
    arg[2] = center;
    arg[3] = &r_sphere;
    res[0] = &half_angle;
    res[1] = &bearing;
    res[2] = &miss;
    res[3] = &t_close;
    ccm_gen_cone_angles(arg, res, iw, w, 0);
    return t_close > 0.0 && miss < r_sphere * (1.0 - CCM_TANGENT_TOL);
}

static double turn_rate(double speed, double radius)
{
    const casadi_real *arg[ccm_gen_turn_rate_SZ_ARG + 1];
    casadi_real *res[ccm_gen_turn_rate_SZ_RES + 1];
    casadi_int iw[ccm_gen_turn_rate_SZ_IW + 1];
    casadi_real w[ccm_gen_turn_rate_SZ_W + 1];
    double out = 0.0;
    arg[0] = &speed;
    arg[1] = &radius;
    res[0] = &out;
    ccm_gen_turn_rate(arg, res, iw, w, 0);
    return out;
}

/* R2 and ell of the three arcs (ccm_opt.models.geometry.maneuver). */
static void three_arcs(double speed, double dd, double r_sphere, double offset, double *r2,
                       double *ell)
{
    const casadi_real *arg[ccm_gen_maneuver_SZ_ARG + 1];
    casadi_real *res[ccm_gen_maneuver_SZ_RES + 1];
    casadi_int iw[ccm_gen_maneuver_SZ_IW + 1];
    casadi_real w[ccm_gen_maneuver_SZ_W + 1];
    int i;
    arg[0] = &speed;
    arg[1] = &dd;
    arg[2] = &r_sphere;
    arg[3] = &offset;
    for (i = 0; i < ccm_gen_maneuver_SZ_RES + 1; ++i) {
        res[i] = NULL; /* outputs not read are not written */
    }
    res[5] = r2;
    res[8] = ell;
    ccm_gen_maneuver(arg, res, iw, w, 0);
}

/* alpha and ell of the sharp turn (ccm_opt.models.geometry.sharp_maneuver, Eq. 4.1). */
static void sharp_turn(double speed, double dd, double r_sphere, double offset, double *alpha,
                       double *ell)
{
    const casadi_real *arg[ccm_gen_sharp_maneuver_SZ_ARG + 1];
    casadi_real *res[ccm_gen_sharp_maneuver_SZ_RES + 1];
    casadi_int iw[ccm_gen_sharp_maneuver_SZ_IW + 1];
    casadi_real w[ccm_gen_sharp_maneuver_SZ_W + 1];
    int i;
    arg[0] = &speed;
    arg[1] = &dd;
    arg[2] = &r_sphere;
    arg[3] = &offset;
    for (i = 0; i < ccm_gen_sharp_maneuver_SZ_RES + 1; ++i) {
        res[i] = NULL; /* outputs not read are not written */
    }
    res[0] = alpha;
    res[2] = ell;
    ccm_gen_sharp_maneuver(arg, res, iw, w, 0);
}

/* A vector turned about a unit axis (ccm_opt.models.kinematics.rotate_about_axis). */
static void rotate(const double vec[3], const double axis[3], double angle, double out[3])
{
    const casadi_real *arg[ccm_gen_rotate_about_axis_SZ_ARG + 1];
    casadi_real *res[ccm_gen_rotate_about_axis_SZ_RES + 1];
    casadi_int iw[ccm_gen_rotate_about_axis_SZ_IW + 1];
    casadi_real w[ccm_gen_rotate_about_axis_SZ_W + 1];
    arg[0] = vec;
    arg[1] = axis;
    arg[2] = &angle;
    res[0] = out;
    ccm_gen_rotate_about_axis(arg, res, iw, w, 0);
}

/* The angle between two vectors (ccm_opt.models.kinematics.angle_between). */
static double angle_between(const double a[3], const double b[3])
{
    const casadi_real *arg[ccm_gen_angle_between_SZ_ARG + 1];
    casadi_real *res[ccm_gen_angle_between_SZ_RES + 1];
    casadi_int iw[ccm_gen_angle_between_SZ_IW + 1];
    casadi_real w[ccm_gen_angle_between_SZ_W + 1];
    double out = 0.0;
    arg[0] = a;
    arg[1] = b;
    res[0] = &out;
    ccm_gen_angle_between(arg, res, iw, w, 0);
    return out;
}

static void turn_command(const double vel[3], const double omega[3], double acc[3])
{
    const casadi_real *arg[ccm_gen_turn_command_SZ_ARG + 1];
    casadi_real *res[ccm_gen_turn_command_SZ_RES + 1];
    casadi_int iw[ccm_gen_turn_command_SZ_IW + 1];
    casadi_real w[ccm_gen_turn_command_SZ_W + 1];
    double x[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    x[3] = vel[0];
    x[4] = vel[1];
    x[5] = vel[2];
    arg[0] = x;
    arg[1] = omega;
    res[0] = acc;
    ccm_gen_turn_command(arg, res, iw, w, 0);
}

/* The plan at detection (ccm_opt.sim.guidance.planar.plan_about): the plane of the
 * maneuver, the side of the turn and the three arcs (or the sharp turn); region 1 begins,
 * or the path is clear. */
static void plan(ccm_law_state *s, double t, const double pos[3], const double vel[3],
                 const double center[3])
{
    const double rs = s->params.r_sphere;
    double speed = norm3(vel);
    double tangent[3], side[3], rel[3], n[3], b[3];
    double along_side, side_norm, dist, lateral, h, p, r_eff, dd_eff, r2 = NAN, ell = 0.0;
    double alpha = NAN, rates[3];
    static const double curvature_signs[3] = {1.0, -1.0, 1.0};
    static const double sharp_signs[3] = {0.0, -1.0, 0.0}; /* regions 1 and 3 straight */
    const int sharp = s->params.maneuver == CCM_MANEUVER_SHARP;
    const double *signs = sharp ? sharp_signs : curvature_signs;
    int i, k;
    for (i = 0; i < 3; ++i) {
        tangent[i] = vel[i] / speed;
    }
    along_side = dot3(s->params.side, tangent);
    for (i = 0; i < 3; ++i) {
        side[i] = s->params.side[i] - tangent[i] * along_side;
    }
    side_norm = norm3(side);
    if (!(side_norm > 1e-6)) {
        /* the velocity lies along params.side: the plane of the maneuver is undefined */
        s->decided = 1;
        s->status = CCM_CANNOT_AVOID;
        return;
    }
    for (i = 0; i < 3; ++i) {
        side[i] /= side_norm;
        rel[i] = center[i] - pos[i];
    }
    dist = norm3(rel);
    s->decided = 1;
    s->detection_range = dist;
    s->detection_time = t;
    for (i = 0; i < 3; ++i) {
        s->detection_point[i] = pos[i];
        s->tangent[i] = tangent[i];
    }
    if (!collision_course(pos, vel, center, rs)) {
        return; /* the path is clear: fly on */
    }
    lateral = dot3(rel, side);
    for (i = 0; i < 3; ++i) {
        if (fabs(lateral) > CCM_ON_PATH_TOL * dist) {
            n[i] = -copysign(1.0, lateral) * side[i];
        } else {
            n[i] = s->params.turn < 0 ? -side[i] : side[i];
        }
    }
    cross3(tangent, n, b);
    h = -dot3(rel, n);
    p = dot3(rel, b);
    r_eff = sqrt(rs * rs - p * p);
    dd_eff = sqrt(fmax(dist * dist - p * p, 0.0));
    if (!(dd_eff > r_eff)) {
        s->status = CCM_CANNOT_AVOID; /* Eq. 4.8 has no arcs */
        return;
    }
    if (sharp) {
        sharp_turn(speed, dd_eff, r_eff, h, &alpha, &ell);
        rates[0] = 0.0;
        rates[1] = turn_rate(speed, r_eff);
        rates[2] = 0.0;
    } else {
        three_arcs(speed, dd_eff, r_eff, h, &r2, &ell);
        rates[0] = turn_rate(speed, r2);
        rates[1] = turn_rate(speed, r_eff);
        rates[2] = rates[0];
    }
    if (!(isfinite(rates[0]) && isfinite(rates[1]) && isfinite(ell)) ||
        (sharp && !isfinite(alpha))) {
        s->status = CCM_CANNOT_AVOID; /* no finite arcs: fly straight rather than NaN */
        return;
    }
    for (i = 0; i < 3; ++i) {
        s->avoid_direction[i] = n[i];
        s->normal[i] = b[i];
    }
    for (k = 0; k < 3; ++k) {
        for (i = 0; i < 3; ++i) {
            s->turn_rate[k][i] = signs[k] * rates[k] * b[i] + 0.0;
        }
    }
    s->r2 = r2;
    s->alpha = alpha;
    s->r_effective = r_eff;
    s->ell = ell;
    s->region = CCM_REGION_1;
}

int ccm_law_init(ccm_law_state *state, const ccm_law_params *params)
{
    ccm_law_state s;
    double side_norm;
    int i, k;
    if (state == NULL || params == NULL) {
        return CCM_ERR_NULL;
    }
    if (!isfinite(params->r_sphere) || !isfinite(params->detection_distance) ||
        !finite3(params->path_origin) || !finite3(params->side) ||
        !isfinite(params->speed_min)) {
        return CCM_ERR_NONFINITE;
    }
    side_norm = norm3(params->side);
    if (!isfinite(params->lead)) {
        return CCM_ERR_NONFINITE;
    }
    if (!(params->r_sphere > 0.0) || !(params->speed_min > 0.0) || !(params->lead >= 0.0) ||
        (params->turn != 1 && params->turn != -1) || !(fabs(side_norm - 1.0) <= 1e-9) ||
        (params->maneuver != CCM_MANEUVER_CURVATURE && params->maneuver != CCM_MANEUVER_SHARP) ||
        (params->transition != CCM_TRANSITION_HEADING &&
         params->transition != CCM_TRANSITION_DISTANCE)) {
        return CCM_ERR_RANGE;
    }
    if (!(params->detection_distance > params->r_sphere)) {
        return CCM_ERR_DETECTION;
    }
    s.magic = CCM_MAGIC;
    s.params = *params;
    s.steps = 0;
    s.region = CCM_REGION_CRUISE;
    s.decided = 0;
    s.status = CCM_OK;
    s.detection_time = NAN;
    for (i = 0; i < 3; ++i) {
        s.detection_point[i] = NAN;
        s.tangent[i] = 0.0;
        s.avoid_direction[i] = 0.0;
        s.normal[i] = 0.0;
        for (k = 0; k < 3; ++k) {
            s.turn_rate[k][i] = 0.0;
        }
    }
    s.r2 = NAN;
    s.alpha = NAN;
    s.detection_range = NAN;
    s.r_effective = NAN;
    s.ell = 0.0;
    *state = s;
    return CCM_OK;
}

int ccm_law_step(ccm_law_state *state, double t, const double own_position[3],
                 const double own_velocity[3], const double obstacle_estimate[3],
                 ccm_command *command)
{
    return ccm_law_step_measured(state, t, own_position, own_velocity, NULL, obstacle_estimate,
                                 command);
}

int ccm_law_step_measured(ccm_law_state *state, double t, const double own_position[3],
                          const double own_velocity[3], const double own_acceleration[3],
                          const double obstacle_estimate[3], ccm_command *command)
{
    ccm_law_state s;
    ccm_command out;
    signals_t g, rate;
    double lead, velocity[3], jump = 0.0;
    int i, reset = 0;
    if (state == NULL || own_position == NULL || own_velocity == NULL ||
        obstacle_estimate == NULL || command == NULL) {
        return CCM_ERR_NULL;
    }
    if (state->magic != CCM_MAGIC || state->region < CCM_REGION_CRUISE ||
        state->region > CCM_REGION_REJOINED) {
        return CCM_ERR_STATE;
    }
    lead = state->params.lead;
    if (own_acceleration == NULL && lead > 0.0) {
        return CCM_ERR_NULL; /* anticipation needs the acceleration */
    }
    if (!isfinite(t) || !finite3(own_position) || !finite3(own_velocity) ||
        !finite3(obstacle_estimate) ||
        (own_acceleration != NULL && !finite3(own_acceleration))) {
        return CCM_ERR_NONFINITE;
    }
    if (!(norm3(own_velocity) >= state->params.speed_min)) {
        return CCM_ERR_SPEED;
    }
    s = *state;
    g = planar_signals(&s, own_position, own_velocity, obstacle_estimate);
    if (lead > 0.0 && s.region >= CCM_REGION_1 && s.region <= CCM_REGION_3) {
        /* each region ends on its signal a lead ahead, g + lead dg/dt */
        rate = planar_signal_rates(&s, own_position, own_velocity, own_acceleration,
                                   obstacle_estimate);
        g.range_rate = g.range_rate + lead * rate.range_rate;
        g.path_offset = g.path_offset + lead * rate.path_offset;
        g.heading_offset = g.heading_offset + lead * rate.heading_offset;
        g.detection = g.detection + lead * rate.detection;
    }
    for (i = 0; i < 3; ++i) {
        velocity[i] = own_velocity[i];
    }
    switch (s.region) {
    case CCM_REGION_CRUISE:
        if (!s.decided) {
            int detected;
            if (s.steps == 0) {
                /* a start on or inside the detection sphere, closing (Eq. 4.16) */
                double rel[3];
                for (i = 0; i < 3; ++i) {
                    rel[i] = own_position[i] - obstacle_estimate[i];
                }
                detected = norm3(rel) <= s.params.detection_distance *
                                             (1.0 + CCM_DETECTION_RTOL) &&
                           g.range_rate < 0.0;
            } else {
                detected = -g.detection >= 0.0; /* within dd */
            }
            if (detected && lead > 0.0) {
                /* the vehicle answers a lead late: plan from where it is a lead on */
                double ahead[3];
                for (i = 0; i < 3; ++i) {
                    ahead[i] = own_position[i] + lead * own_velocity[i];
                }
                plan(&s, t + lead, ahead, own_velocity, obstacle_estimate);
            } else if (detected) {
                plan(&s, t, own_position, own_velocity, obstacle_estimate);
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
    case CCM_REGION_1: /* the tangent point: the range rate rises through 0 */
        if (g.range_rate >= 0.0) {
            s.region = CCM_REGION_2;
        }
        break;
    case CCM_REGION_2: /* off the avoidance circle: the distance to the path below ell */
        if (-g.path_offset >= 0.0) {
            s.region = CCM_REGION_3;
        }
        break;
    case CCM_REGION_3:
        if (s.params.transition == CCM_TRANSITION_DISTANCE) {
            /* a detection distance away again: settled onto the commanded direction at the
             * speed flown (ccm_opt.sim.guidance.base.settle_velocity) */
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
            /* the commanded path reached: the jump back onto the commanded direction */
            if (-g.path_offset >= 0.0) {
                jump = -atan2(dot3(own_velocity, s.avoid_direction),
                              dot3(own_velocity, s.tangent));
                rotate(own_velocity, s.normal, jump, velocity);
                reset = 1;
                s.region = CCM_REGION_REJOINED;
            }
        } else if (g.heading_offset >= 0.0) { /* the commanded heading regained */
            s.region = CCM_REGION_REJOINED;
        }
        break;
    default:
        break;
    }
    s.steps += 1;
    for (i = 0; i < 3; ++i) {
        int turning = s.region >= CCM_REGION_1 && s.region <= CCM_REGION_3;
        out.turn_rate[i] = turning ? s.turn_rate[s.region - 1][i] : 0.0;
    }
    turn_command(velocity, out.turn_rate, out.acceleration);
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
