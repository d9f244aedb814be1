"""The per-case results of the lockstep engine, bit for bit against recorded values.

A regression guard on how a flight's samples become its row: building the scenario of a
case, preparing it, making its trajectory, judging it (status and detail) and measuring it
(every metric, every column of ``simulate_cases``). The values were recorded once from the
engine as it was (``python tests/sim/test_results_identity.py --record`` writes
``tests/data/results_identity.json``); a change that only makes these steps cheaper must give
the same numbers to the last bit: the test compares floats by their bits (NaN to NaN), the
strings as strings and each trajectory's sample arrays by a SHA-256 of their bytes.

The last bit of a float depends on the build (numpy's reductions, the C library's sin and
cos, the compiled CasADi functions), so the exact comparison is made only in the
environment the values were recorded in (Python, numpy, CasADi and the machine type, stored
with them); elsewhere it is skipped, saying why. The engines' agreement to their tolerances
on every machine is the business of ``test_batch.py``.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
import sys
from pathlib import Path

import casadi
import numpy as np
import pytest

from ccm_opt.models.geometry import G0
from ccm_opt.sim.dynamic_models import FirstOrderLag
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.replay import simulate_batch
from ccm_opt.sim.scenario import Scenario
from ccm_opt.sim.vehicles import Vehicle
from ccm_opt.studies.encounters import intruder_scenario
from ccm_opt.studies.experiment import _case_dt, case_scenario, simulate_cases

FIXTURE = Path(__file__).parent.parent / "data" / "results_identity.json"
A_MAX = 5 * G0
ARRAYS = ("t", "position", "velocity", "region", "turn_rate")


def _environment() -> dict:
    """What the last bits depend on."""
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "casadi": casadi.__version__,
        "machine": platform.machine(),
        "system": platform.system(),
        # numpy's SIMD kernels (and the BLAS's, chosen at run time for the CPU) vary with the
        # CPU's instruction sets: another set, other last bits
        "cpu": sorted(
            name for name, on in np._core._multiarray_umath.__cpu_features__.items() if on
        ),
    }


def _experiment_cases():
    """Direct-experimentation cases: the benchmark's grid at dd = 300 m, and others of
    random detection distances (some radii beyond dd: not flown)."""
    rng = np.random.default_rng(2024)
    v = np.concatenate([rng.uniform(20.0, 127.0, 160), rng.uniform(20.0, 200.0, 40)])
    dd = np.concatenate([np.full(160, 300.0), rng.uniform(100.0, 600.0, 40)])
    rs = np.concatenate([rng.uniform(50.0, 265.0, 160), dd[160:] * rng.uniform(0.1, 1.05, 40)])
    return v, dd, rs


def _encounter(rng, plane: str) -> Scenario:
    """A static obstacle ahead of the vehicle, off its path, found in cruise."""
    speed = rng.uniform(20.0, 120.0)
    dd = rng.uniform(150.0, 600.0)
    rs = dd * rng.uniform(0.15, 0.8)
    heading = rng.uniform(-np.pi, np.pi)
    elevation = rng.uniform(-0.5, 0.5) if plane == "3d" else 0.0
    t = np.array(
        [
            math.cos(elevation) * math.cos(heading),
            math.cos(elevation) * math.sin(heading),
            -math.sin(elevation),
        ]
    )
    side = np.cross(t, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    up = np.cross(t, side)
    miss = rs * rng.uniform(0.0, 1.3)  # some clear the zone: no maneuver
    angle = rng.uniform(-np.pi, np.pi) if plane == "3d" else rng.choice([0.0, np.pi])
    offset = miss * (math.cos(angle) * side + math.sin(angle) * up)
    start = rng.uniform(-500.0, 500.0, 3) * [1, 1, 0.1]
    ahead = rng.uniform(10.0, 300.0) if rng.uniform() < 0.85 else -rng.uniform(50.0, 400.0)
    center = start + (dd + ahead) * t + offset
    return Scenario(tuple(start), tuple(speed * t), Obstacle(tuple(center)), rs, dd, plane=plane)


def _encounters() -> list[Scenario]:
    """Random static encounters (horizontal and 3D, some behind or clear), intruders and
    lagging vehicles."""
    rng = np.random.default_rng(2025)
    cases = [_encounter(rng, plane) for plane in ("horizontal", "3d") for _ in range(8)]
    cases += [
        intruder_scenario(
            rng.uniform(0.3, 2.8),
            rng.uniform(5.0, 60.0),
            speed=rng.uniform(60.0, 120.0),
            miss=rng.uniform(0.0, 100.0),
        )
        for _ in range(4)
    ]
    for tau in (0.1, 0.5):
        dd = rng.uniform(200.0, 500.0)
        rs = dd * rng.uniform(0.2, 0.6)
        cases.append(
            Scenario(
                (0.0, 0.0, 0.0),
                (rng.uniform(30.0, 90.0), 0.0, 0.0),
                Obstacle((dd + 50.0, rs * rng.uniform(-0.8, 0.8), 0.0)),
                rs,
                dd,
                vehicle=Vehicle(a_max=8 * G0, dynamics=FirstOrderLag(tau)),
            )
        )
    cases += [
        Scenario((0, 0, 0), (50, 0, 0), Obstacle((-150, 20, 0)), 100.0, 300.0),  # behind
        Scenario((0, 0, 0), (50, 0, 0), Obstacle((-300, 20, 0)), 100.0, 300.0),  # out of reach
        Scenario(
            (0, 0, 0),
            (80, 0, 0),
            Obstacle((400, 20, 0), 10.0),
            100.0,
            300.0,
            vehicle=Vehicle(2 * G0),
        ),
        Scenario((0, 0, 0), (50, 0, 0), Obstacle((400, 0, -30)), 100.0, 300.0, plane="vertical"),
        Scenario((0, 0, 0), (50, 0, 0), Obstacle((0, -400, 0), velocity=(0, 50, 0)), 100.0, 300.0),
        Scenario(
            (0, 0, 0), (50, 0, 0), Obstacle((400, 300, 0), velocity=(0, -40, 0)), 100.0, 300.0
        ),
        intruder_scenario(
            math.pi,
            100.0,
            detection_distance=160.0,
            r_sphere=150.0,
            obstacle_radius=140.0,
            speed=100.0,
        ),
        intruder_scenario(
            2.0,
            120.0,
            detection_distance=200.0,
            r_sphere=150.0,
            obstacle_radius=120.0,
            speed=100.0,
        ),
    ]
    return cases


def _column(values) -> list:
    """A table column as plain JSON values (floats exactly: JSON writes their repr)."""
    out = []
    for x in values:
        if isinstance(x, str | bool | np.bool_):
            out.append(x if isinstance(x, str) else bool(x))
        elif isinstance(x, int | np.integer):
            out.append(int(x))
        else:
            out.append(float(x))
    return out


def _digest(traj) -> str:
    """SHA-256 of a trajectory's sample arrays, dtype and shape included."""
    h = hashlib.sha256()
    for name in ARRAYS:
        a = np.ascontiguousarray(getattr(traj, name))
        h.update(f"{name}{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _text_digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _column_digest(values) -> str:
    """SHA-256 of a column's values: floats by their bits, the rest by their repr."""
    return _text_digest(repr(_bits(_column(values))))


def _flight_record(traj) -> dict:
    """What a trajectory holds beyond its table row."""
    return {
        "digest": _digest(traj),
        "a_lat_peak": float(traj.a_lat_peak),
        "exceeds_a_max": bool(traj.exceeds_a_max),
        "clearance_radius": float(traj.clearance_radius),
        "events": [[e.time, e.name, e.region_from, e.region_to] for e in traj.events],
        "plan": None if traj.plan is None else _text_digest(repr(traj.plan)),
        "integrator_calls": int(traj.integrator_calls),
    }


def _table(frame, digest: bool = False) -> dict:
    """A table's columns, each as its values or (``digest``) their SHA-256."""
    each = _column_digest if digest else _column
    return {c: each(frame[c].tolist()) for c in frame.columns}


def _measure() -> dict:
    """Every value the guard compares, from the engine as it is now."""
    v, dd, rs = _experiment_cases()
    cases = simulate_cases(v, dd, rs, 50.0, A_MAX)
    flown = [i for i in range(v.size) if rs[i] < dd[i]]
    scenarios = [case_scenario(float(v[i]), float(dd[i]), float(rs[i])) for i in flown]
    steps = [_case_dt(float(v[i]), float(dd[i])) for i in flown]
    family = simulate_batch(scenarios, dt=steps, engine="batch", trajectories=True)
    others = simulate_batch(_encounters(), dt=0.05, trajectories=True)
    sharp = simulate_batch(_encounters()[:6], "sharp", dt=0.05, trajectories=True)
    return {
        "cases": _table(cases),
        "family_table": _table(family.table, digest=True),  # 198 rows of 36 columns
        "encounters_table": _table(others.table),
        "sharp_table": _table(sharp.table),
        "family_flights": [
            _text_digest(repr(_bits(_flight_record(t)))) for t in family.trajectories
        ],
        "encounters_flights": [_flight_record(t) for t in others.trajectories],
        "sharp_flights": [_flight_record(t) for t in sharp.trajectories],
    }


def _bits(x):
    """A value compared by its bits: a float's exact form, NaN equal to NaN."""
    if isinstance(x, float):
        return "nan" if math.isnan(x) else x.hex()
    if isinstance(x, list):
        return [_bits(y) for y in x]
    if isinstance(x, dict):
        return {k: _bits(y) for k, y in x.items()}
    return x


@pytest.fixture(scope="module")
def recorded() -> dict:
    data = json.loads(FIXTURE.read_text(encoding="utf-8"))
    here = _environment()
    if data["environment"] != here:
        pytest.skip(
            f"the values were recorded in {data['environment']}, this is {here}: the last bits "
            "of a float are the build's (re-record with --record on the code before a change)"
        )
    return data


@pytest.fixture(scope="module")
def measured(recorded) -> dict:
    return _measure()


@pytest.mark.parametrize(
    "part",
    [
        "cases",
        "family_table",
        "encounters_table",
        "sharp_table",
        "family_flights",
        "encounters_flights",
        "sharp_flights",
    ],
)
def test_results_are_the_recorded_ones_to_the_last_bit(recorded, measured, part):
    want, got = recorded[part], measured[part]
    if isinstance(want, dict):
        assert list(got) == list(want)
        for column in want:
            assert _bits(got[column]) == _bits(want[column]), column
    else:
        assert len(got) == len(want)
        for k, (g, w) in enumerate(zip(got, want, strict=True)):
            assert _bits(g) == _bits(w), k


def test_the_recorded_cases_cover_the_statuses(recorded):
    # the guard is worth its name only if the cases meet the judge's branches
    statuses = set(recorded["cases"]["status"])
    assert {"Simulated", "Infeasible_Limits", "Not_Flown"} <= statuses
    flown = set(recorded["encounters_table"]["status"]) | set(recorded["sharp_table"]["status"])
    codes = ("ok", "Collision", "Sphere_Violated", "No_Detection")
    assert {*codes, "No_Maneuver", "A_Max_Exceeded"} <= flown


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: python tests/sim/test_results_identity.py --record")
    record = {"environment": _environment(), **_measure()}
    FIXTURE.write_text(
        json.dumps(record, indent=0, separators=(",", ":")) + "\n", encoding="utf-8"
    )
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size:,} bytes)")
