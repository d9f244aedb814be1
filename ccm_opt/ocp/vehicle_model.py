"""One mesh of the optimal avoidance for a vehicle whose dynamics are not the ideal point mass:
the time-domain transcription of its model (:mod:`~ccm_opt.ocp.time_domain`), its margin
brought to the fixed point, the command flown again and checked."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .._casadi import scalar_call
from ..errors import InvalidParameterError
from ..models.kinematics import angle_between
from ..sim.obstacles import is_moving
from ..sim.replay import simulate
from ..sim.vehicles import PointMass
from . import margin as _margin
from .margin import MARGIN_RTOL, clearance_margin
from .mesh_gap import _MeshEnergy
from .methods import TRANSCRIPTIONS
from .optimum import VERIFY_RTOL, OptimalAvoidance
from .point_mass import _margin_status, _point_mass_avoidance
from .problem import _frame
from .time_domain import VehicleOptimum, _vehicle_flight_path, _vehicle_guess, solve_vehicle

__all__: list[str] = []


def _vehicle_checks(scenario) -> None:
    """What :func:`optimal_avoidance` refuses of a vehicle model, before any work."""
    model = scenario.vehicle.dynamics
    if model.command_size != 3:
        raise InvalidParameterError(
            "vehicle.dynamics",
            model,
            "the vehicle transcription commands a NED acceleration (command_size 3)",
        )
    if not getattr(model, "smooth", True):  # Ipopt needs derivatives of the dynamics
        raise InvalidParameterError(
            "vehicle.dynamics",
            model,
            "clips its response (a rate or bank limit), which the "
            "transcription cannot differentiate; its optimum is not computed",
        )
    if is_moving(scenario.obstacle):
        raise InvalidParameterError(
            "scenario.obstacle",
            scenario.obstacle.motion,
            "the optimum for a vehicle model "
            "avoids an obstacle at rest (a moving one: the ideal point mass only)",
        )


def _vehicle_avoidance(
    scenario,
    n_intervals,
    warm_start,
    space,
    t_max,
    clearance_samples,
    ccm,
    progress,
    options,
    guess_path=None,
    full=True,
) -> OptimalAvoidance:
    """One mesh of :func:`optimal_avoidance` for a vehicle whose dynamics are not the ideal
    point mass: the time-domain transcription of its model (:mod:`~ccm_opt.ocp.time_domain`),
    the margin brought to its fixed point and the solution checked re-flown, as for the point
    mass (``progress``: the call's tqdm bar, or None). ``guess_path``: another mesh's
    optimal flight, the guess when given (no inner solve
    of the point mass); the result is without the estimate of the gap. With ``full=False``
    (a companion mesh) a :class:`_MeshEnergy`, the command not flown again."""
    model = scenario.vehicle.dynamics
    # the encounter of the ideal point mass: the same detection point, and the rejoin point
    # where its CCM maneuver (flown exactly) regains the line, so that the optimum for the
    # vehicle and the point mass's solve for the same end point
    ideal = scenario.replace(
        vehicle=dataclasses.replace(scenario.vehicle, dynamics=PointMass()), radius_solution=None
    )  # the radius kept, as sized for the vehicle
    exact = simulate(ideal)
    t_det, t_rej = exact.event_time(1), exact.event_time(4)
    if exact.plan is None or not exact.plan.needed or not math.isfinite(t_rej):
        raise InvalidParameterError(
            "scenario", scenario.name or scenario, "its CCM replay has no complete maneuver"
        )
    speed, r_obs, a_max = scenario.speed, scenario.obstacle.radius, scenario.vehicle.a_max
    frame, origin = _frame(exact.plan), np.asarray(exact.plan.detection_point, dtype=float)
    end = exact.position[np.searchsorted(exact.t, t_rej)]
    length = float((end - origin) @ frame[0])
    center = np.asarray(scenario.obstacle.center, dtype=float)
    x0 = model.initial_state(origin, speed * frame[0])
    dims, n, n_sub = (1 if space == "plane" else 2), n_intervals, clearance_samples
    ref = ccm  # warm_start="ccm": the CCM replay of this vehicle, from detection to its rejoin
    if guess_path is not None:  # another mesh's optimum for this vehicle
        ref = guess_path
    elif warm_start == "cold":  # the ideal point mass's optimum, which knows nothing of CCM
        pm, _ = _point_mass_avoidance(
            ideal, n, "cold", space, t_max, n_sub, exact, None, options, TRANSCRIPTIONS["ipopt"]
        )
        ref = ccm if pm.trajectory is None else pm.trajectory
    inside = (ref.region >= 1) & (ref.region <= 3)
    t0 = ref.t[inside][0]
    guess = _vehicle_guess(
        model,
        x0,
        ref.t[inside] - t0,
        ref.position[inside],
        ref.velocity[inside],
        np.cross(ref.turn_rate[inside], ref.velocity[inside]),
        n,
    )
    kappa = a_max / speed**2 if math.isfinite(a_max) else 1.0 / r_obs if r_obs > 0 else 0.0
    margin = clearance_margin(speed * guess["t"][-1] / ((n - 2) * n_sub), 0.0, kappa, r_obs)
    need, solve_time, iterations, solves, consistent = math.nan, 0.0, 0, 0, False
    while True:
        t_start = time.perf_counter()
        sol = solve_vehicle(
            model,
            x0,
            frame,
            length,
            center,
            r_obs + margin,
            a_max,
            dims,
            guess,
            n,
            n_sub,
            t_max,
            options,
            progress=progress,
        )
        solve_time += time.perf_counter() - t_start
        iterations, solves = iterations + sol["iterations"], solves + 1
        if not sol["success"]:
            need = math.nan
            break
        # bounds that the free end intervals do not move from solve to solve: every
        # interval is at most duration / (n - 2) long, and the curvature at most the
        # limit's (the flown |a_lat| <= a_max), unless the path reads more
        spacing = sol["speed_max"] * sol["duration"] / (n - 2) / n_sub
        need = clearance_margin(spacing, 0.0, max(sol["curvature_max"], kappa), r_obs)
        consistent = need <= margin <= need * (1.0 + MARGIN_RTOL)
        if consistent or solves == _margin.MARGIN_SOLVES:
            break
        margin, guess = need * (1.0 + 0.5 * MARGIN_RTOL), sol["guess"]
    if not full:
        return _MeshEnergy(
            sol["energy"] if sol["success"] else math.nan, sol["status"], iterations, solve_time
        )
    common = dict(
        ccm=ccm,
        n_intervals=n,
        warm_start=warm_start,
        iterations=iterations,
        solve_time=solve_time,
        margin=margin,
        margin_needed=need,
        solves=solves,
        stats=sol["stats"],
        multipliers={k[4:]: v for k, v in sol.items() if k.startswith("lam_")},
    )
    if not sol["success"]:
        nan = math.nan
        return OptimalAvoidance(
            trajectory=None,
            feasible=False,
            status=sol["status"],
            detail="",
            energy=nan,
            duration=nan,
            path_length=nan,
            peak_a_lat=nan,
            min_distance=nan,
            resimulated_min_distance=nan,
            rejoin_error=nan,
            rejoin_heading_error=nan,
            **common,
        )
    traj, nodes, flown, resim_energy = _vehicle_flight_path(
        model,
        scenario,
        ccm,
        frame,
        x0,
        t_det,
        sol["command"],
        sol["t"],
        a_max,
        command_before=sol["command_before"],
    )
    inside = (traj.region >= 1) & (traj.region <= 3)
    distance = float(np.min(np.linalg.norm(sol["dense"] - center, axis=1)))
    resim_distance = float(np.min(np.linalg.norm(traj.position[inside] - center, axis=1)))
    target = origin + length * frame[0]
    v_end = flown[-1, 3:6]
    rejoin = float(np.linalg.norm(flown[-1, 0:3] - target))
    heading = scalar_call(angle_between, v_end, frame[0])["angle"]
    state_error = float(np.max(np.linalg.norm(nodes[:, 0:3] - sol["states"][:, 0:3], axis=1)))
    tol = VERIFY_RTOL * length
    checks = [
        (
            distance >= r_obs - tol,
            f"passes {distance:.6g} m from the obstacle center, inside its radius {r_obs:.6g} m",
        ),
        (
            resim_distance >= r_obs - tol,
            f"re-flown, passes {resim_distance:.6g} m from the "
            f"obstacle center, inside its radius {r_obs:.6g} m",
        ),
        (
            traj.a_lat_peak <= a_max * (1 + VERIFY_RTOL),
            f"peak flown a_lat {traj.a_lat_peak:.6g} m/s^2 > a_max {a_max:.6g} m/s^2",
        ),
        (rejoin <= tol, f"re-flown, ends {rejoin:.3g} m from the rejoin point"),
        (heading <= 1e-6, f"re-flown, ends {heading:.3g} rad off the commanded direction"),
        (
            state_error <= tol,
            f"re-flown, the states at the nodes are {state_error:.3g} m from the transcription's",
        ),
        (
            sol["duration"] <= t_max * (1 + VERIFY_RTOL),
            f"duration {sol['duration']:.6g} s > max_duration {t_max:.6g} s",
        ),
    ]
    failed = "; ".join(text for ok, text in checks if not ok)
    status, failed = _margin_status(sol["status"], failed, common)
    optimum = VehicleOptimum(
        model=model,
        t=sol["t"],
        states=sol["states"],
        command=sol["command"],
        resimulated_states=nodes,
        state_error=state_error,
        resimulated_energy=resim_energy,
        regularization=sol["regularization"],
        command_before=sol["command_before"],
    )
    t_flown = np.append(
        0.0, sol["t"][:-1, None] + np.diff(sol["t"])[:, None] * np.arange(1, 17) / 16
    ).ravel()
    path_length = float(np.trapezoid(np.linalg.norm(flown[:, 3:6], axis=1), t_flown))
    return OptimalAvoidance(
        trajectory=traj,
        feasible=not failed,
        status=status,
        detail=failed,
        energy=sol["energy"],
        duration=sol["duration"],
        path_length=path_length,
        peak_a_lat=traj.a_lat_peak,
        min_distance=distance,
        resimulated_min_distance=resim_distance,
        rejoin_error=rejoin,
        rejoin_heading_error=heading,
        vehicle=optimum,
        **common,
    )
