/* ccm_3d.c: the geometric 3D form of the reactive law, the plane chosen in flight.
 *
 * Written by ccm_opt @VERSION@. The 3D law flies the planar law of ccm_planar.c in the
 * plane spanned by the velocity and an avoidance direction n, which it chooses itself at
 * detection from the measured velocity and the obstacle estimate, as
 * ccm_opt.models.frames.avoidance_direction chooses it for a plane="3d" scenario: away from
 * the obstacle's offset from the line of flight (for an obstacle on that line, the turn of
 * the thesis's Eqs. 5.2-5.3, up where they give none), or a side named in the parameters.
 * The flight frame (heading and elevation, the DCM of Eq. 4.14) and the thesis's rates are
 * the generated functions of ccm_generated.c; this file holds the sequence.
 */
#include <math.h>
#include <stddef.h>

#include "ccm.h"
#include "ccm_generated.h"

#define CCM_MAGIC_3D 0x43434d33UL /* "CCM3" */

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double norm3(const double a[3])
{
    return sqrt(dot3(a, a));
}

static int finite3(const double a[3])
{
    return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

/* Heading and elevation of a velocity (ccm_opt.models.kinematics.heading_elevation). */
static void flight_angles(const double vel[3], double *chi, double *gamma)
{
    const casadi_real *arg[ccm_gen_heading_elevation_SZ_ARG + 1];
    casadi_real *res[ccm_gen_heading_elevation_SZ_RES + 1];
    casadi_int iw[ccm_gen_heading_elevation_SZ_IW + 1];
    casadi_real w[ccm_gen_heading_elevation_SZ_W + 1];
    arg[0] = vel;
    res[0] = chi;
    res[1] = gamma;
    ccm_gen_heading_elevation(arg, res, iw, w, 0);
}

/* The right of the heading and the up side of the elevation: the body y axis and minus the
 * body z axis of the DCM of Eq. 4.14 (ccm_opt.models.frames.flight_frame). */
static void flight_frame(double chi, double gamma, double right[3], double up[3])
{
    const casadi_real *arg[ccm_gen_body_to_ned_SZ_ARG + 1];
    casadi_real *res[ccm_gen_body_to_ned_SZ_RES + 1];
    casadi_int iw[ccm_gen_body_to_ned_SZ_IW + 1];
    casadi_real w[ccm_gen_body_to_ned_SZ_W + 1];
    double dcm[9]; /* column-major */
    int i;
    arg[0] = &chi;
    arg[1] = &gamma;
    res[0] = dcm;
    ccm_gen_body_to_ned(arg, res, iw, w, 0);
    for (i = 0; i < 3; ++i) {
        right[i] = dcm[3 + i] + 0.0;
        up[i] = -dcm[6 + i] + 0.0;
    }
}

/* Eqs. 5.2-5.3 (ccm_opt.models.frames.thesis_rates) at unit curvature, without the band. */
static void thesis_rates(double gamma, double chi, double speed, double unit_tan,
                         double *elevation_rate, double *heading_rate)
{
    const casadi_real *arg[ccm_gen_thesis_rates_SZ_ARG + 1];
    casadi_real *res[ccm_gen_thesis_rates_SZ_RES + 1];
    casadi_int iw[ccm_gen_thesis_rates_SZ_IW + 1];
    casadi_real w[ccm_gen_thesis_rates_SZ_W + 1];
    const double curvature = 1.0, band = 0.0;
    arg[0] = &gamma;
    arg[1] = &chi;
    arg[2] = &speed;
    arg[3] = &curvature;
    arg[4] = &band;
    arg[5] = &unit_tan;
    res[0] = elevation_rate;
    res[1] = heading_rate;
    ccm_gen_thesis_rates(arg, res, iw, w, 0);
}

/* The thesis's turn at a velocity on the path (ccm_opt.models.frames.thesis_turn_direction),
 * up where Eqs. 5.2-5.3 give none. */
static void thesis_turn(const double vel[3], double n[3])
{
    double chi, gamma, right[3], up[3], turn[3], phidot, mudot, size, speed = norm3(vel);
    double unit_tan;
    int i;
    flight_angles(vel, &chi, &gamma);
    /* the thesis's first fix at heading and elevation both "0 deg" */
    unit_tan = fabs(remainder(chi, CCM_TWO_PI)) <= CCM_ZERO_ANGLE_TOL &&
                       fabs(gamma) <= CCM_ZERO_ANGLE_TOL
                   ? 1.0
                   : 0.0;
    thesis_rates(gamma, chi, speed, unit_tan, &phidot, &mudot);
    flight_frame(chi, gamma, right, up);
    for (i = 0; i < 3; ++i) {
        turn[i] = phidot * up[i] + mudot * cos(gamma) * right[i];
    }
    size = norm3(turn);
    for (i = 0; i < 3; ++i) {
        n[i] = size > CCM_NO_TURN_TOL * speed ? turn[i] / size + 0.0 : up[i];
    }
}

/* The side of the plane for the velocity and the obstacle of this step: 1, or 0 when the
 * parameters name no plane (a direction along the velocity). */
static int choose_side(const ccm_law3d_params *p, const double vel[3], const double center[3],
                       double side[3])
{
    double tangent[3], rel[3], lateral[3], along, size, speed = norm3(vel);
    double chi, gamma, right[3], up[3];
    int i;
    for (i = 0; i < 3; ++i) {
        tangent[i] = vel[i] / speed;
    }
    switch (p->avoidance) {
    case CCM_AVOID_AWAY:
        /* the offset from the commanded line, through path_origin along the velocity (the
         * commanded direction in cruise): the same from any point of the line */
        for (i = 0; i < 3; ++i) {
            rel[i] = center[i] - p->path_origin[i];
        }
        along = dot3(rel, tangent);
        for (i = 0; i < 3; ++i) {
            lateral[i] = rel[i] - along * tangent[i];
        }
        size = norm3(lateral);
        if (size > CCM_ON_PATH_TOL * norm3(rel)) {
            for (i = 0; i < 3; ++i) {
                side[i] = -lateral[i] / size + 0.0;
            }
        } else {
            thesis_turn(vel, side);
        }
        return 1;
    case CCM_AVOID_VECTOR: {
        double vec[3], scale = 0.0, vec_norm;
        for (i = 0; i < 3; ++i) {
            scale = fmax(scale, fabs(p->direction[i]));
        }
        for (i = 0; i < 3; ++i) {
            vec[i] = p->direction[i] / scale; /* scaled: no overflow or underflow */
        }
        along = dot3(vec, tangent);
        for (i = 0; i < 3; ++i) {
            lateral[i] = vec[i] - along * tangent[i];
        }
        size = norm3(lateral);
        vec_norm = norm3(vec);
        if (!(size > CCM_PARALLEL_TOL * vec_norm)) {
            return 0;
        }
        for (i = 0; i < 3; ++i) {
            side[i] = lateral[i] / size;
        }
        return 1;
    }
    default: /* a side of the flight frame */
        flight_angles(vel, &chi, &gamma);
        flight_frame(chi, gamma, right, up);
        for (i = 0; i < 3; ++i) {
            if (p->avoidance == CCM_AVOID_HORIZONTAL) {
                side[i] = right[i];
            } else if (p->avoidance == CCM_AVOID_VERTICAL) {
                side[i] = up[i];
            } else {
                side[i] = cos(p->angle) * up[i] + sin(p->angle) * right[i] + 0.0;
            }
        }
        return 1;
    }
}

int ccm_law3d_init(ccm_law3d_state *state, const ccm_law3d_params *params)
{
    ccm_law3d_state s;
    ccm_law_params planar;
    int i, code;
    if (state == NULL || params == NULL) {
        return CCM_ERR_NULL;
    }
    if (!isfinite(params->angle) || !finite3(params->direction)) {
        return CCM_ERR_NONFINITE;
    }
    if (params->avoidance < CCM_AVOID_AWAY || params->avoidance > CCM_AVOID_VECTOR ||
        (params->avoidance == CCM_AVOID_VECTOR && !(norm3(params->direction) > 0.0))) {
        return CCM_ERR_RANGE;
    }
    planar.r_sphere = params->r_sphere;
    planar.detection_distance = params->detection_distance;
    for (i = 0; i < 3; ++i) {
        planar.path_origin[i] = params->path_origin[i];
        planar.side[i] = i == 0 ? 1.0 : 0.0; /* chosen at detection */
    }
    planar.turn = params->turn;
    planar.speed_min = params->speed_min;
    planar.lead = params->lead;
    planar.maneuver = params->maneuver;
    planar.transition = params->transition;
    code = ccm_law_init(&s.planar, &planar);
    if (code != CCM_OK) {
        return code;
    }
    s.magic = CCM_MAGIC_3D;
    s.params = *params;
    for (i = 0; i < 3; ++i) {
        s.side[i] = 0.0;
    }
    *state = s;
    return CCM_OK;
}

int ccm_law3d_step(ccm_law3d_state *state, double t, const double own_position[3],
                   const double own_velocity[3], const double obstacle_estimate[3],
                   ccm_command *command)
{
    return ccm_law3d_step_measured(state, t, own_position, own_velocity, NULL,
                                   obstacle_estimate, command);
}

int ccm_law3d_step_measured(ccm_law3d_state *state, double t, const double own_position[3],
                            const double own_velocity[3], const double own_acceleration[3],
                            const double obstacle_estimate[3], ccm_command *command)
{
    ccm_law3d_state s;
    int i, code;
    if (state == NULL || own_position == NULL || own_velocity == NULL ||
        obstacle_estimate == NULL || command == NULL) {
        return CCM_ERR_NULL;
    }
    if (state->magic != CCM_MAGIC_3D) {
        return CCM_ERR_STATE;
    }
    s = *state;
    if (s.planar.region == CCM_REGION_CRUISE && !s.planar.decided && finite3(own_position) &&
        finite3(own_velocity) && finite3(obstacle_estimate) &&
        norm3(own_velocity) >= s.params.speed_min) {
        /* the plane of a detection at this step: from the measured velocity and obstacle */
        if (choose_side(&s.params, own_velocity, obstacle_estimate, s.side)) {
            for (i = 0; i < 3; ++i) {
                s.planar.params.side[i] = s.side[i];
            }
        } else {
            /* no plane: the planar law's side along the velocity, flown straight */
            for (i = 0; i < 3; ++i) {
                s.side[i] = 0.0;
                s.planar.params.side[i] = own_velocity[i] / norm3(own_velocity);
            }
        }
    }
    code = ccm_law_step_measured(&s.planar, t, own_position, own_velocity, own_acceleration,
                                 obstacle_estimate, command);
    if (code < 0) {
        return code; /* neither *state nor *command written */
    }
    *state = s;
    return code;
}
