"""Encounters read from files: MIT Lincoln Laboratory waypoint CSVs and DAIDALUS ``.daa`` files.

Two public layouts carry the encounters the detect-and-avoid community flies:

- the waypoint CSVs of MIT Lincoln Laboratory's encounter tools, one row per aircraft per
  second: ``ID, Time, lat, lon, alt_AGL_ft`` and/or ``alt_MSL_ft``, ``speed_kts``,
  ``heading_deg``, ``dh_fpm`` (:func:`read_waypoints`);
- NASA DAIDALUS's ``.daa`` scenarios: a line of column names, a line of units in brackets,
  then one line per aircraft per time, the first aircraft named being the ownship, with
  geodetic (``lat lon alt``) or Euclidean (``sx sy sz``) positions and the velocity as
  ``trk gs vs`` or ``vx vy vz`` (:func:`read_daa`).

Both become :class:`WaypointTrajectory` objects in a local North-East-Down frame in SI units,
through :func:`~ccm_opt.models.geodesy.geodetic_to_ned` (the package's one geodetic
conversion). :func:`pair_encounter` then places an intruder's trajectory against the own
vehicle's at a chosen horizontal and vertical miss distance and time of closest approach,
as the MIT LL tools pair independently sampled trajectories, and returns the intruder as a
:class:`~ccm_opt.sim.obstacles.Track` a :class:`~ccm_opt.sim.scenario.Scenario` flies.

Every reader checks the whole file before converting anything: a bad file raises
:class:`~ccm_opt.errors.InvalidParameterError` whose parameter is the offending column (or
``path``) and whose message names the file, the line (1-based, as an editor shows it) and
the column (1-based, with its name). A missing file is an :class:`InvalidParameterError`
naming the path too, like every other bad argument.
"""

from __future__ import annotations

import csv
import html
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..._validation import (
    check_choice,
    check_instance,
    path_value,
    real_array,
    real_number,
    vector3,
    within_interval,
)
from ...errors import InvalidParameterError
from ...models.geodesy import ALTITUDE_RANGE, ecef_to_ned_rotation, geodetic_to_ned
from ...models.well_clear import FOOT
from ...sim.obstacles import Obstacle, Track

__all__ = [
    "DAA_UNITS",
    "FPM",
    "KNOT",
    "NAUTICAL_MILE",
    "DaaScenario",
    "PairedEncounter",
    "WaypointFile",
    "WaypointTrajectory",
    "pair_encounter",
    "read_daa",
    "read_waypoints",
]

KNOT = 1852.0 / 3600.0
"""One knot in metres per second: a nautical mile (1852 m, exactly) per hour."""
NAUTICAL_MILE = 1852.0
"""One nautical mile in metres (exact, by international agreement)."""
FPM = FOOT / 60.0
"""One foot per minute in metres per second (``FOOT`` = 0.3048 m, exact)."""

_DEG = math.pi / 180.0

DAA_UNITS: dict[str, tuple[str, float]] = {
    "none": ("none", 1.0),
    "unitless": ("none", 1.0),
    "unspecified": ("none", 1.0),
    "-": ("none", 1.0),
    "deg": ("angle", _DEG),
    "rad": ("angle", 1.0),
    "m": ("length", 1.0),
    "km": ("length", 1000.0),
    "ft": ("length", FOOT),
    "nmi": ("length", NAUTICAL_MILE),
    "nm": ("length", NAUTICAL_MILE),
    "m/s": ("speed", 1.0),
    "knot": ("speed", KNOT),
    "kn": ("speed", KNOT),
    "kts": ("speed", KNOT),
    "ft/s": ("speed", FOOT),
    "fpm": ("speed", FPM),
    "ft/min": ("speed", FPM),
    "s": ("time", 1.0),
    "min": ("time", 60.0),
    "h": ("time", 3600.0),
}
"""The unit names a ``.daa`` file may declare (case-insensitive), each with its dimension and
its size in SI units (radians for angles). ``NM`` is DAIDALUS's own spelling of ``nmi``, and
``-`` its "unitless"."""

_ALTITUDES = {"msl": "alt_MSL_ft", "agl": "alt_AGL_ft"}


# -- results -----------------------------------------------------------------------------------


@dataclass(frozen=True, repr=False, eq=False)
class WaypointTrajectory:
    """One aircraft's trajectory read from a file, in a local NED frame and SI units.

    Attributes
    ----------
    id : str
        The aircraft's identifier in the file (``ID`` or ``NAME``).
    t : ndarray, shape (n,)
        Times [s], strictly increasing, ``n >= 2``.
    ned : ndarray, shape (n, 3)
        Positions ``[north, east, down]`` [m] about the file's origin.
    velocity : ndarray, shape (n, 3)
        The velocity the file states at each waypoint, NED [m/s] (``down`` is minus the
        vertical rate). It is what the file says, not the slope between waypoints: a
        :class:`~ccm_opt.sim.obstacles.Track` made of the waypoints (:meth:`track`) flies
        the slopes.
    altitude_reference : str
        Which altitude was read: ``"MSL"`` or ``"AGL"`` (waypoint files), ``"geodetic"``
        (a ``.daa`` file's ``alt``) or ``"euclidean"`` (its ``sz``).

    Notes
    -----
    ``speed = sqrt(v_n**2 + v_e**2)``, ``heading = atan2(v_e, v_n)`` (clockwise from north,
    in (-pi, pi]) and ``vertical_rate = -v_d`` are read from :attr:`velocity`.
    """

    id: str
    t: np.ndarray
    ned: np.ndarray
    velocity: np.ndarray
    altitude_reference: str

    def __post_init__(self) -> None:
        t = real_array("t", self.t, "a list of times [s]")
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise InvalidParameterError(
                "t", self.t, "must be at least two finite, strictly increasing times [s]"
            )
        for name in ("t", "ned", "velocity"):
            array = np.array(real_array(name, getattr(self, name)), dtype=float)
            if name != "t" and (array.shape != (t.size, 3) or not np.all(np.isfinite(array))):
                raise InvalidParameterError(
                    name, getattr(self, name), f"must be {t.size} finite NED vectors, one a time"
                )
            array.flags.writeable = False
            object.__setattr__(self, name, array)
        object.__setattr__(self, "id", str(self.id))

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def speed(self) -> np.ndarray:
        """Horizontal (ground) speed at each waypoint [m/s]."""
        return np.hypot(self.velocity[:, 0], self.velocity[:, 1])

    @property
    def heading(self) -> np.ndarray:
        """Course over the ground, clockwise from north [rad], in (-pi, pi]."""
        return np.arctan2(self.velocity[:, 1], self.velocity[:, 0])

    @property
    def vertical_rate(self) -> np.ndarray:
        """Rate of climb [m/s], positive up."""
        return -self.velocity[:, 2]

    def track(self) -> Track:
        """The waypoints as a :class:`~ccm_opt.sim.obstacles.Track` (straight segments)."""
        return Track(self.t, self.ned)

    def to_dataframe(self) -> pd.DataFrame:
        """One row per waypoint: ``id, t, north, east, down, v_north, v_east, v_down``."""
        return pd.DataFrame(
            {
                "id": self.id,
                "t": self.t,
                **{n: self.ned[:, k] for k, n in enumerate(("north", "east", "down"))},
                **{f"v_{n}": self.velocity[:, k] for k, n in enumerate(("north", "east", "down"))},
            }
        )

    def _summary(self) -> str:
        return (
            f"{self.id!r}: {len(self)} waypoints, t = {self.t[0]:g}..{self.t[-1]:g} s, "
            f"altitude {self.altitude_reference}"
        )

    def __repr__(self) -> str:
        return f"WaypointTrajectory({self._summary()})"

    def _repr_html_(self) -> str:
        return _html_table(type(self).__name__, [("trajectory", self._summary())])


@dataclass(frozen=True, repr=False, eq=False)
class WaypointFile:
    """The trajectories of a waypoint file, in one NED frame (:func:`read_waypoints`).

    Attributes
    ----------
    path : str
        The file read.
    origin : tuple of float
        The frame's origin ``(latitude_deg, longitude_deg, altitude)`` [deg, deg, m].
    altitude_column : str
        The altitude column read (``"alt_MSL_ft"`` or ``"alt_AGL_ft"``).
    trajectories : tuple of WaypointTrajectory
        In the order their IDs first appear in the file.
    """

    path: str
    origin: tuple[float, float, float]
    altitude_column: str
    trajectories: tuple[WaypointTrajectory, ...]

    def __len__(self) -> int:
        return len(self.trajectories)

    def __iter__(self):
        return iter(self.trajectories)

    @property
    def ids(self) -> tuple[str, ...]:
        """The trajectories' IDs, in file order."""
        return tuple(tr.id for tr in self.trajectories)

    def __getitem__(self, key) -> WaypointTrajectory:
        """The trajectory of an ID (str, as in the file) or at a position (int)."""
        if isinstance(key, int | np.integer):
            return self.trajectories[key]
        for tr in self.trajectories:
            if tr.id == str(key):
                return tr
        raise KeyError(f"no trajectory {key!r} in {self.path} (IDs: {', '.join(self.ids)})")

    def to_dataframe(self) -> pd.DataFrame:
        """Every waypoint of every trajectory, one row each (see WaypointTrajectory)."""
        return pd.concat([tr.to_dataframe() for tr in self.trajectories], ignore_index=True)

    def _lines(self) -> list[tuple[str, str]]:
        lat, lon, alt = self.origin
        return [
            ("file", self.path),
            ("origin", f"{lat:.7f} deg, {lon:.7f} deg, {alt:.2f} m"),
            ("altitude", self.altitude_column),
            *(("trajectory", tr._summary()) for tr in self.trajectories),
        ]

    def __repr__(self) -> str:
        return "<WaypointFile" + "".join(f"\n  {a:<11}{b}" for a, b in self._lines()) + ">"

    def _repr_html_(self) -> str:
        return _html_table(type(self).__name__, self._lines())


@dataclass(frozen=True, repr=False, eq=False)
class DaaScenario:
    """A DAIDALUS scenario: the ownship and its intruders in the ownship's NED frame.

    Attributes
    ----------
    path : str
        The file read.
    frame : str
        ``"geodetic"`` (``lat lon alt``) or ``"euclidean"`` (``sx sy sz``).
    origin : tuple of float
        The frame's origin: the ownship's first position, ``(latitude_deg, longitude_deg,
        altitude)`` [deg, deg, m] in a geodetic file, ``(x, y, z)`` [m] (east, north, up)
        in a Euclidean one.
    ownship : WaypointTrajectory
        The first aircraft named in the file.
    intruders : tuple of WaypointTrajectory
        The others, in the order they first appear.
    """

    path: str
    frame: str
    origin: tuple[float, float, float]
    ownship: WaypointTrajectory
    intruders: tuple[WaypointTrajectory, ...]

    def to_dataframe(self) -> pd.DataFrame:
        """Every state of every aircraft, with a column ``role`` (ownship or intruder)."""
        parts = []
        for role, tr in [("ownship", self.ownship), *(("intruder", i) for i in self.intruders)]:
            part = tr.to_dataframe()
            part.insert(0, "role", role)
            parts.append(part)
        return pd.concat(parts, ignore_index=True)

    def _lines(self) -> list[tuple[str, str]]:
        return [
            ("file", self.path),
            ("frame", f"{self.frame}, origin {', '.join(f'{x:.7g}' for x in self.origin)}"),
            ("ownship", self.ownship._summary()),
            *(("intruder", tr._summary()) for tr in self.intruders),
        ]

    def __repr__(self) -> str:
        return "<DaaScenario" + "".join(f"\n  {a:<9}{b}" for a, b in self._lines()) + ">"

    def _repr_html_(self) -> str:
        return _html_table(type(self).__name__, self._lines())


@dataclass(frozen=True, repr=False, eq=False)
class PairedEncounter:
    """An own trajectory and an intruder placed against it (:func:`pair_encounter`).

    Times are counted from the own vehicle's first waypoint (``t = 0`` there), as a
    :class:`~ccm_opt.sim.scenario.Scenario` counts them.

    Attributes
    ----------
    intruder : Track
        The intruder's rotated and translated waypoints; ``Obstacle(None, radius,
        motion=intruder)`` (or :meth:`obstacle`) flies it.
    own_start : tuple of float
        The own vehicle's first position, NED [m].
    own_velocity : tuple of float
        Its velocity on its first segment, NED [m/s] (a Scenario's ``velocity``).
    own_speed : float
        ``|own_velocity|`` [m/s].
    own_heading : float
        Its course on the first segment, clockwise from north [rad].
    t_cpa : float
        The time of closest approach [s], on this clock.
    hmd, vmd : float
        The horizontal miss distance [m] and the vertical one [m], positive when the
        intruder is above at ``t_cpa``.
    side : str
        ``"right"`` or ``"left"``: where the intruder is, at ``t_cpa``, of the own vehicle's
        course.
    rotation : float
        The angle the intruder's trajectory was turned about the vertical, clockwise seen
        from above [rad].
    translation : tuple of float
        The NED shift applied after the rotation [m].
    relative_speed : float
        The horizontal speed of the intruder relative to the own vehicle at ``t_cpa``
        [m/s]; zero means the separation never changes and ``t_cpa`` is a convention.
    time_offset : float
        The own vehicle's first time on the files' clock [s] (subtracted from every time).
    """

    intruder: Track
    own_start: tuple[float, float, float]
    own_velocity: tuple[float, float, float]
    own_speed: float
    own_heading: float
    t_cpa: float
    hmd: float
    vmd: float
    side: str
    rotation: float
    translation: tuple[float, float, float]
    relative_speed: float
    time_offset: float

    def obstacle(self, radius: float = 0.0) -> Obstacle:
        """The intruder as an :class:`~ccm_opt.sim.obstacles.Obstacle` of ``radius`` [m]."""
        return Obstacle(None, radius, motion=self.intruder)

    def to_dict(self) -> dict:
        """The scalar fields (the track is left out), for a table of encounters."""
        return {
            "t_cpa": self.t_cpa,
            "hmd": self.hmd,
            "vmd": self.vmd,
            "side": self.side,
            "own_speed": self.own_speed,
            "own_heading": self.own_heading,
            "rotation": self.rotation,
            "relative_speed": self.relative_speed,
            "time_offset": self.time_offset,
        }

    def _lines(self) -> list[tuple[str, str]]:
        return [
            (
                "CPA",
                f"t = {self.t_cpa:.6g} s, HMD {self.hmd:.6g} m ({self.side}), "
                f"VMD {self.vmd:.6g} m",
            ),
            (
                "own",
                f"start {tuple(round(x, 3) for x in self.own_start)} m, speed "
                f"{self.own_speed:.6g} m/s, heading {math.degrees(self.own_heading):.4g} deg",
            ),
            ("intruder", f"{self.intruder!r}, turned {math.degrees(self.rotation):.4g} deg"),
        ]

    def __repr__(self) -> str:
        return "<PairedEncounter" + "".join(f"\n  {a:<9}{b}" for a, b in self._lines()) + ">"

    def _repr_html_(self) -> str:
        return _html_table(type(self).__name__, self._lines())


def _html_table(title: str, lines: list[tuple[str, str]]) -> str:
    rows = "".join(
        f"<tr><th style='text-align:left'>{html.escape(a)}</th>"
        f"<td style='text-align:left'>{html.escape(b)}</td></tr>"
        for a, b in lines
    )
    return f"<b>{title}</b><table>{rows}</table>"


# -- reading and checking a table of text fields -------------------------------------------------


class _Table:
    """A file's data rows as text fields, with the line each came from, checked once."""

    def __init__(self, path: Path, header: list[str], rows: list[list[str]], lines: list[int]):
        self.path = path
        self.header = header
        self.rows = rows
        self.lines = lines
        self._lower = [h.strip().lower() for h in header]

    def fail(self, line: int, column: int | None, name: str, value, reason: str):
        """Raise naming the file, the line and (when there is one) the column."""
        where = f"in {self.path}, line {line}"
        if column is not None:
            where += f", column {column + 1} ({self.header[column]})"
        raise InvalidParameterError(name, value, f"{where}: {reason}")

    def find(self, *names: str) -> int | None:
        """Index of the first column called any of ``names`` (case-insensitive)."""
        for n in names:
            if n.lower() in self._lower:
                return self._lower.index(n.lower())
        return None

    def require(self, *names: str) -> int:
        k = self.find(*names)
        if k is None:
            self.fail(
                1,
                None,
                names[0],
                None,
                f"missing column {' or '.join(repr(n) for n in names)} "
                f"(the columns are {', '.join(self.header)})",
            )
        return k

    def numbers(self, k: int) -> np.ndarray:
        """Column ``k`` as floats: every field a finite number, or raise naming it."""
        out = np.empty(len(self.rows))
        for i, row in enumerate(self.rows):
            text = row[k].strip()
            try:
                out[i] = float(text)
            except ValueError:
                self.fail(self.lines[i], k, self.header[k], text, "is not a number")
            if not math.isfinite(out[i]):
                self.fail(self.lines[i], k, self.header[k], text, "must be finite")
        return out

    def within(self, k: int, values: np.ndarray, limits, unit: str, rows=None) -> None:
        """Raise at the first field of column ``k`` outside ``limits`` (within_interval)."""
        rows = np.arange(len(self.rows)) if rows is None else np.asarray(rows)
        try:
            within_interval(self.header[k], values, limits, unit=unit)
        except InvalidParameterError as err:
            i = int(rows[np.argmax((values < limits[0]) | (values > limits[1]))])
            self.fail(self.lines[i], k, self.header[k], self.rows[i][k].strip(), err.reason)

    def groups(self, k_id: int) -> dict[str, list[int]]:
        """Row indices of each identifier, in the order the identifiers first appear."""
        out: dict[str, list[int]] = {}
        for i, row in enumerate(self.rows):
            name = row[k_id].strip()
            if not name:
                self.fail(self.lines[i], k_id, self.header[k_id], name, "is empty")
            out.setdefault(name, []).append(i)
        return out

    def check_times(self, k_time: int, times: np.ndarray, groups, k_id: int) -> None:
        """Each aircraft's times strictly increase, and it has two waypoints at least."""
        for name, idx in groups.items():
            if len(idx) < 2:
                self.fail(
                    self.lines[idx[0]],
                    k_id,
                    self.header[k_id],
                    name,
                    "has a single waypoint; a trajectory needs two at least",
                )
            t = times[idx]
            steps = np.diff(t)
            if np.any(steps <= 0):
                j = idx[int(np.argmax(steps <= 0)) + 1]
                self.fail(
                    self.lines[j],
                    k_time,
                    self.header[k_time],
                    self.rows[j][k_time].strip(),
                    f"times of {name!r} must strictly increase (the previous one is "
                    f"{times[idx[int(np.argmax(steps <= 0))]]:g})",
                )


def _open_lines(path) -> tuple[Path, list[str]]:
    p = path_value("path", path)
    if not p.is_file():
        what = "is not a file" if p.exists() else "does not exist"
        raise InvalidParameterError("path", str(p), f"{p} {what}")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidParameterError("path", str(p), f"{p} cannot be read: {err}") from None
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise InvalidParameterError("path", str(p), f"in {p}, line 1: the file is empty")
    return p, lines


def _table(p: Path, numbered: list[tuple[int, list[str]]]) -> _Table:
    """The header (first entry) and data rows; every row as long as the header."""
    (_, header), body = numbered[0], numbered[1:]
    header = [h.strip() for h in header]
    table = _Table(p, header, [r for _, r in body], [n for n, _ in body])
    if not body:
        table.fail(numbered[0][0], None, "path", str(p), "no data after the header")
    for n, row in body:
        if len(row) != len(header):
            table.fail(
                n,
                min(len(row), len(header) - 1),
                "path",
                str(p),
                f"has {len(row)} fields where the header names {len(header)} columns",
            )
    return table


# -- MIT Lincoln Laboratory waypoint files --------------------------------------------------------


def read_waypoints(path, *, origin=None, altitude=None) -> WaypointFile:
    """Read an MIT Lincoln Laboratory waypoint CSV into NED trajectories in SI units.

    Parameters
    ----------
    path : str or os.PathLike
        A CSV with a header line naming the columns ``ID, Time, lat, lon``, an altitude
        (``alt_MSL_ft`` and/or ``alt_AGL_ft``), ``speed_kts``, ``heading_deg`` and
        ``dh_fpm`` (case-insensitive, in any order; other columns are ignored), then one
        row per aircraft per time: times [s], latitude and longitude [deg], altitude [ft],
        speed [kt], heading [deg clockwise from north], vertical rate [ft/min, up]. Rows of
        several IDs may follow each other or interleave.
    origin : array_like (3,), optional
        The NED frame's origin ``(latitude_deg, longitude_deg, altitude)`` [deg, deg, m];
        default: the first waypoint of the first trajectory (its altitude from the column
        read, in metres).
    altitude : {"msl", "agl"}, optional
        The altitude column to read; default ``alt_MSL_ft`` where the file has it, else
        ``alt_AGL_ft``. The result names the one read.

    Returns
    -------
    WaypointFile
        ``path``, ``origin``, ``altitude_column`` and ``trajectories`` (one
        :class:`WaypointTrajectory` per ID, in file order).

    Raises
    ------
    InvalidParameterError
        Before anything is converted, naming the file, the line and the column: a missing
        or empty file, a missing column, a row of the wrong length, a field that is not a
        finite number, a latitude beyond +-90 deg or a longitude beyond +-180 deg, an
        altitude outside :data:`~ccm_opt.models.geodesy.ALTITUDE_RANGE`, a negative speed,
        a vertical rate larger than the speed, an ID with a single waypoint, times of an ID
        that do not strictly increase; and a bad ``origin`` or ``altitude``.

    Notes
    -----
    Positions: ``ned = geodetic_to_ned(lat, lon, 0.3048 alt_ft, *origin)`` (WGS-84, through
    ECEF), the altitude taken as the height above the ellipsoid. The MIT LL files write the
    MSL altitude of a trajectory flown in a flat local frame (their level flights gain
    altitude as the Earth curves away below them), so the MSL column reads back as the
    flat-frame trajectory; AGL (above the ground) is a height over terrain and reads as a
    height over the ellipsoid only where the ground is at sea level.

    Velocity, in SI units (1 kt = 1852/3600 m/s, 1 ft = 0.3048 m, 1 ft/min = 0.3048/60
    m/s): with ``V = speed_kts KNOT``, ``psi = heading_deg pi/180`` and
    ``hdot = dh_fpm FPM``, ``v = (V_h cos(psi), V_h sin(psi), -hdot)`` where
    ``V_h = sqrt(V**2 - hdot**2)``: the speed is the speed along the flight path (the
    example files' 1 Hz positions of a descending aircraft advance by ``V_h``, not ``V``),
    so ``|hdot| > V`` is refused. The velocity is left in the NED axes it is stated in (no
    turn for the Earth's curvature), as the files' flat-frame convention has it (see above).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from ccm_opt.studies.safety.encounter_files import read_waypoints
    >>> text = (
    ...     "ID,Time,lat,lon,alt_MSL_ft,speed_kts,heading_deg,dh_fpm\\n"
    ...     "1,0,40.0,-75.0,1000,100,90,0\\n"
    ...     "1,10,40.0,-74.99397,1000,100,90,0\\n"
    ... )
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "encounter.csv"
    >>> _ = path.write_text(text)
    >>> file = read_waypoints(path)
    >>> file.altitude_column, file.ids
    ('alt_MSL_ft', ('1',))
    >>> tr = file["1"]
    >>> round(float(tr.ned[1, 1]), 1), round(float(tr.speed[0]), 4)  # east [m], 100 kt [m/s]
    (514.9, 51.4444)
    """
    if altitude is not None:
        check_choice("altitude", altitude, tuple(_ALTITUDES))
    if origin is not None:
        origin = vector3("origin", origin)
        within_interval("origin[0] (latitude)", origin[0], (-90.0, 90.0), unit="degrees")
        within_interval("origin[1] (longitude)", origin[1], (-180.0, 180.0), unit="degrees")
        within_interval("origin[2] (altitude)", origin[2], ALTITUDE_RANGE, unit="m")
    p, text_lines = _open_lines(path)
    numbered = [
        (n, row)
        for n, row in enumerate(csv.reader(text_lines), start=1)
        if any(f.strip() for f in row)
    ]
    table = _table(p, numbered)
    k_id = table.require("ID")
    k_time = table.require("Time")
    k_lat = table.require("lat")
    k_lon = table.require("lon")
    if altitude is None:
        k_alt = table.find(_ALTITUDES["msl"])
        k_alt = table.require(_ALTITUDES["agl"], _ALTITUDES["msl"]) if k_alt is None else k_alt
    else:
        k_alt = table.require(_ALTITUDES[altitude])
    k_speed = table.require("speed_kts")
    k_heading = table.require("heading_deg")
    k_dh = table.require("dh_fpm")

    times, lat, lon = table.numbers(k_time), table.numbers(k_lat), table.numbers(k_lon)
    alt = table.numbers(k_alt) * FOOT
    speed, heading, dh = (table.numbers(k) for k in (k_speed, k_heading, k_dh))
    table.within(k_lat, lat, (-90.0, 90.0), "degrees")
    table.within(k_lon, lon, (-180.0, 180.0), "degrees")
    table.within(k_alt, alt, ALTITUDE_RANGE, "m")
    table.within(k_speed, speed, (0.0, math.inf), "kt")
    steep = np.abs(dh * FPM) > speed * KNOT
    if steep.any():
        i = int(np.argmax(steep))
        table.fail(
            table.lines[i],
            k_dh,
            table.header[k_dh],
            table.rows[i][k_dh].strip(),
            f"climbs faster than the speed ({table.rows[i][k_speed].strip()} kt) allows",
        )
    groups = table.groups(k_id)
    table.check_times(k_time, times, groups, k_id)

    # checked: the conversion
    first = next(iter(groups.values()))[0]
    if origin is None:
        origin = (float(lat[first]), float(lon[first]), float(alt[first]))
    ned = np.reshape(geodetic_to_ned(lat, lon, alt, *origin), (-1, 3))
    psi = heading * _DEG
    ground = np.sqrt(np.maximum((speed * KNOT) ** 2 - (dh * FPM) ** 2, 0.0))
    velocity = np.column_stack([ground * np.cos(psi), ground * np.sin(psi), -dh * FPM])
    reference = "MSL" if table.header[k_alt].lower() == _ALTITUDES["msl"].lower() else "AGL"
    trajectories = tuple(
        WaypointTrajectory(name, times[idx], ned[idx], velocity[idx], reference)
        for name, idx in groups.items()
    )
    return WaypointFile(str(p), tuple(origin), table.header[k_alt], trajectories)


# -- DAIDALUS .daa files --------------------------------------------------------------------------

_FIELDS = re.compile(r"[,\s]+")
_GEODETIC = (("lat",), ("lon",), ("alt",))
_EUCLIDEAN = (("sx", "x"), ("sy", "y"), ("sz", "z"))
_TRACK = (("trk",), ("gs",), ("vs",))
_COMPONENTS = (("vx",), ("vy",), ("vz",))
_DIMENSION = {
    "lat": "angle",
    "lon": "angle",
    "alt": "length",
    "sx": "length",
    "sy": "length",
    "sz": "length",
    "trk": "angle",
    "gs": "speed",
    "vs": "speed",
    "vx": "speed",
    "vy": "speed",
    "vz": "speed",
    "time": "time",
}


_PARAMETER = re.compile(r"^\s*[^\s=]+\s+=\s")


def _split(line: str) -> list[str]:
    return [f for f in _FIELDS.split(line.strip()) if f]


def _is_units_line(line: str) -> bool:
    """DAIDALUS's rule: a bracketed first field, or half the fields known unit names."""
    fields = _split(line)
    known = sum(f.strip("[]").lower() in DAA_UNITS for f in fields)
    return fields[0].startswith("[") or 2 * known >= len(fields)


def read_daa(path) -> DaaScenario:
    """Read a DAIDALUS ``.daa`` scenario: the ownship and its intruders in NED, SI units.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.daa`` file: a line of column names, a line of their units in brackets
        (``[deg]``), then one line per aircraft per time; fields are separated by commas
        and/or blanks, and blank lines and lines starting with ``#`` are skipped. The
        columns (case-insensitive, any order, others ignored): ``NAME``; the position as
        ``lat lon alt`` or ``sx sy sz`` (also ``x y z``: east, north, up); the velocity as
        ``trk gs vs`` (course clockwise from north, ground speed, vertical speed up) or
        ``vx vy vz`` (east, north, up), in either pair with either position; ``time``.
        Units are read from their names (:data:`DAA_UNITS`, with or without brackets),
        each of a column read checked against the column's dimension (the columns not
        read are ignored, with their units); the units line is required here
        (DAIDALUS takes a file without one to be in its internal units). ``key = value``
        parameter lines before the column names are skipped.

    Returns
    -------
    DaaScenario
        The first aircraft named is the ownship, the others are intruders; positions are
        NED about the ownship's first position.

    Raises
    ------
    InvalidParameterError
        Before anything is converted, naming the file, the line and the column: a missing
        or empty file, no units line, a missing column, an unknown unit or one of the
        wrong dimension, a row of the wrong length, a field that is not a finite number, a
        latitude or longitude out of range, an aircraft with a single state, times of an
        aircraft that do not strictly increase, a file with one aircraft only.

    Notes
    -----
    Each field is multiplied by its unit's size (:data:`DAA_UNITS`: 1 knot = 1852/3600
    m/s, 1 ft = 0.3048 m, 1 fpm = 0.3048/60 m/s, 1 nmi = 1852 m, 1 deg = pi/180 rad).
    Geodetic positions: ``ned = geodetic_to_ned(lat, lon, alt, *origin)`` with the
    ownship's first position as the origin, ``alt`` taken as the height above the
    ellipsoid (a geoid undulation constant over the encounter cancels in the local
    frame). Euclidean positions: ``ned = (sy - sy0, sx - sx0,
    -(sz - sz0))``. Velocity: ``v = (gs cos(trk), gs sin(trk), -vs)`` or ``(vy, vx, -vz)``
    in the aircraft's own local level axes; in a geodetic file these are turned into the
    origin's axes, ``C(phi0, lambda0) C(phi, lambda)**T v`` with ``C`` of
    :data:`~ccm_opt.models.geodesy.ecef_to_ned_rotation` (the verticals part by about
    ``d / R``, 0.45 deg 50 km away), so that a level flight far from the origin climbs
    or descends in the origin's frame as its positions do. (A waypoint file's velocities
    are not turned: their files state them in one flat frame, :func:`read_waypoints`.)

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from ccm_opt.studies.safety.encounter_files import read_daa
    >>> text = (
    ...     "NAME sx sy sz trk gs vs time\\n"
    ...     "[none] [nmi] [nmi] [ft] [deg] [knot] [fpm] [s]\\n"
    ...     "own, 0.0, 0.0, 5000, 0, 120, 0, 0\\n"
    ...     "intruder, 0.0, 5.0, 5000, 180, 120, 0, 0\\n"
    ...     "own, 0.0, 0.0333333, 5000, 0, 120, 0, 1\\n"
    ...     "intruder, 0.0, 4.9666667, 5000, 180, 120, 0, 1\\n"
    ... )
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "head_on.daa"
    >>> _ = path.write_text(text)
    >>> daa = read_daa(path)
    >>> daa.ownship.id, [i.id for i in daa.intruders], daa.frame
    ('own', ['intruder'], 'euclidean')
    >>> round(float(daa.intruders[0].ned[0, 0]), 3), round(float(daa.ownship.speed[0]), 4)
    (9260.0, 61.7333)
    """
    p, text_lines = _open_lines(path)
    numbered = [
        (n, line)
        for n, line in enumerate(text_lines, start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not numbered:
        raise InvalidParameterError(
            "path", str(p), f"in {p}, line 1: the file is empty (comments only)"
        )
    while len(numbered) > 1 and _PARAMETER.match(numbered[0][1]):
        numbered = numbered[1:]  # "key = value" parameters before the column names
    header_line, header = numbered[0][0], _split(numbered[0][1])
    if len(numbered) < 2 or not _is_units_line(numbered[1][1]):
        line = numbered[1][0] if len(numbered) > 1 else header_line + 1
        raise InvalidParameterError(
            "units",
            numbered[1][1].strip() if len(numbered) > 1 else None,
            f"in {p}, line {line}: the line after the column names must give their units in "
            "brackets ([none] [deg] ...)",
        )
    units_line, units_text = numbered[1]
    units = [u.strip("[]") for u in _split(units_text)]
    rows = [(n, _split(line)) for n, line in numbered[2:]]
    table = _table(p, [(header_line, header), *rows])
    if len(units) != len(header):
        table.fail(
            units_line,
            None,
            "units",
            units_text.strip(),
            f"gives {len(units)} units for {len(header)} columns",
        )

    def column(names) -> int | None:
        return table.find(*names)

    k_name = table.require("NAME")
    k_time = table.require("time")
    geodetic = [column(c) for c in _GEODETIC]
    euclidean = [column(c) for c in _EUCLIDEAN]
    if all(k is not None for k in geodetic):
        frame, k_pos = "geodetic", geodetic
    elif all(k is not None for k in euclidean):
        frame, k_pos = "euclidean", euclidean
    else:
        table.fail(
            header_line,
            None,
            "position",
            None,
            "missing columns: the position is 'lat lon alt' or 'sx sy sz' (or 'x y z'); "
            f"the columns are {', '.join(header)}",
        )
    track = [column(c) for c in _TRACK]
    components = [column(c) for c in _COMPONENTS]
    if all(k is not None for k in track):
        polar, k_vel = True, track
    elif all(k is not None for k in components):
        polar, k_vel = False, components
    else:
        table.fail(
            header_line,
            None,
            "velocity",
            None,
            f"missing columns: the velocity is 'trk gs vs' or 'vx vy vz'; the columns are "
            f"{', '.join(header)}",
        )

    def scale(k: int, kind: str) -> float:
        unit = units[k].strip()
        known = DAA_UNITS.get(unit.lower())
        if known is None:
            table.fail(
                units_line,
                k,
                "unit",
                unit,
                f"is not a known unit (known: {', '.join(DAA_UNITS)})",
            )
        if known[0] != _DIMENSION[kind]:
            table.fail(
                units_line,
                k,
                "unit",
                unit,
                f"is a unit of {known[0]}, where the column needs one of {_DIMENSION[kind]}",
            )
        return known[1]

    pos_kinds = ("lat", "lon", "alt") if frame == "geodetic" else ("sx", "sy", "sz")
    vel_kinds = ("trk", "gs", "vs") if polar else ("vx", "vy", "vz")
    scales = [scale(k, kind) for k, kind in zip(k_pos + k_vel, pos_kinds + vel_kinds, strict=True)]
    time_scale = scale(k_time, "time")
    pos = [table.numbers(k) * s for k, s in zip(k_pos, scales[:3], strict=True)]
    vel = [table.numbers(k) * s for k, s in zip(k_vel, scales[3:], strict=True)]
    times = table.numbers(k_time) * time_scale
    if frame == "geodetic":
        pos[0], pos[1] = pos[0] / _DEG, pos[1] / _DEG
        table.within(k_pos[0], pos[0], (-90.0, 90.0), "degrees")
        table.within(k_pos[1], pos[1], (-180.0, 180.0), "degrees")
        table.within(k_pos[2], pos[2], ALTITUDE_RANGE, "m")
    if polar:
        table.within(k_vel[1], vel[1], (0.0, math.inf), "(ground speed)")
    groups = table.groups(k_name)
    table.check_times(k_time, times, groups, k_name)
    if len(groups) < 2:
        table.fail(
            table.lines[0], k_name, "NAME", next(iter(groups)), "is the only aircraft: no intruder"
        )

    # checked: the conversion
    first = next(iter(groups.values()))[0]
    if frame == "geodetic":
        origin = tuple(float(c[first]) for c in pos)
        ned = np.reshape(geodetic_to_ned(*pos, *origin), (-1, 3))
    else:
        origin = tuple(float(c[first]) for c in pos)
        ned = np.column_stack([pos[1] - origin[1], pos[0] - origin[0], origin[2] - pos[2]])
    if polar:
        trk, gs, vs = vel
        velocity = np.column_stack([gs * np.cos(trk), gs * np.sin(trk), -vs])
    else:
        velocity = np.column_stack([vel[1], vel[0], -vel[2]])
    if frame == "geodetic":  # each state's local axes into the origin's
        to_origin = ecef_to_ned_rotation(origin[0], origin[1])
        local = np.reshape(ecef_to_ned_rotation(pos[0], pos[1]), (-1, 3, 3))
        velocity = np.einsum("ij,nkj,nk->ni", to_origin, local, velocity)
    velocity = velocity + 0.0
    trajectories = [
        WaypointTrajectory(name, times[idx], ned[idx], velocity[idx], frame)
        for name, idx in groups.items()
    ]
    return DaaScenario(str(p), frame, origin, trajectories[0], tuple(trajectories[1:]))


# -- pairing two trajectories into an encounter ---------------------------------------------------


def _turn(vectors: np.ndarray, angle: float) -> np.ndarray:
    """Horizontal parts of NED vectors turned clockwise (seen from above) by ``angle``."""
    c, s = math.cos(angle), math.sin(angle)
    out = np.array(vectors, dtype=float)
    out[..., 0] = c * vectors[..., 0] - s * vectors[..., 1]
    out[..., 1] = s * vectors[..., 0] + c * vectors[..., 1]
    return out


def _straight_at(tr, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at ``t`` of the straight segment flown then (Track's rule)."""
    track = Track(tr.t, tr.ned)
    return track.position(t), track.velocity(t)


def pair_encounter(
    own, intruder, *, hmd, vmd, t_cpa, side: str = "right", approach_angle=None
) -> PairedEncounter:
    """Place an intruder's trajectory against the own vehicle's at a chosen CPA.

    The MIT Lincoln Laboratory way of building an encounter from two trajectories sampled
    independently: keep the own vehicle's, turn the intruder's about the vertical and shift
    it so that at ``t_cpa`` the horizontal miss is ``hmd``, perpendicular to the relative
    velocity (so the horizontal separation is least then), and the vertical miss is
    ``vmd``.

    Parameters
    ----------
    own, intruder : WaypointTrajectory
        The two trajectories, on one clock; each is flown in straight segments between its
        waypoints (its stated velocities are not used).
    hmd : float
        Horizontal miss distance at ``t_cpa`` [m], >= 0.
    vmd : float
        Vertical miss distance at ``t_cpa`` [m]: positive when the intruder is above
        (``down_intruder - down_own = -vmd``).
    t_cpa : float
        Time of closest approach on the files' clock [s], within both trajectories' times.
    side : {"right", "left"}, default "right"
        Where the intruder is at ``t_cpa``: to the right or to the left of the own
        vehicle's course then (north when it hovers).
    approach_angle : float, optional
        The intruder's course minus the own vehicle's at ``t_cpa`` [rad], clockwise; None
        keeps the intruder's orientation in its file (no rotation).

    Returns
    -------
    PairedEncounter
        The intruder as a :class:`~ccm_opt.sim.obstacles.Track`, the own vehicle's start,
        velocity, speed and heading on its first segment, and the pairing's parameters,
        with times counted from the own vehicle's first waypoint.

    Raises
    ------
    InvalidParameterError
        An ``own`` or ``intruder`` that is not a WaypointTrajectory, a negative or
        non-finite ``hmd``, a non-finite ``vmd``, a ``t_cpa`` outside either
        trajectory's times, an unknown ``side``, a non-finite ``approach_angle``, an own
        trajectory that does not move on its first segment.

    Notes
    -----
    Let ``p_o, v_o`` be the own vehicle's position and velocity at ``t_cpa`` and ``q, w``
    the intruder's (on the segments flown then; velocities are those of the segments,
    which is what a Track flies). The rotation ``R`` by ``phi`` about the vertical,
    clockwise seen from above (``n' = n cos(phi) - e sin(phi)``, ``e' = n sin(phi) + e
    cos(phi)``), takes ``phi = approach_angle - (chi_i - chi_o)`` with ``chi`` the courses
    at ``t_cpa`` (``phi = 0`` when ``approach_angle`` is None). The turned intruder is
    ``R (x - q) + q + d`` with the shift ``d = p_o + m - q``, where the miss vector is
    ``m = (u_n hmd, u_e hmd, -vmd)`` and ``u`` the horizontal unit vector perpendicular to
    the horizontal relative velocity ``v_r = R w - v_o``: ``u = s (v_r,e, -v_r,n) / |v_r|``
    with ``s = +1 or -1`` chosen so that ``u`` points to the requested side of the own
    vehicle's course ``c`` (``u . (-c_e, c_n) > 0`` for "right"; ahead counts as right,
    behind as left, where ``v_r`` is parallel to the course).

    Between ``t_cpa`` and its neighbouring waypoints both aircraft fly straight, so the
    horizontal separation is ``|m_h + v_r (t - t_cpa)|``, whose square
    ``hmd**2 + |v_r|**2 (t - t_cpa)**2`` (the cross term vanishes as ``m_h . v_r = 0``) is
    least at ``t_cpa``, with value ``hmd``. Where ``t_cpa`` falls on a waypoint at which a
    velocity changes, the segment that starts there is used (as Track does), and the
    separation is least at ``t_cpa`` on that side only. Where ``|v_r| = 0`` the separation
    never changes and ``u`` is the own vehicle's right (or left).

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.studies.safety.encounter_files import WaypointTrajectory, pair_encounter
    >>> t = np.array([0.0, 60.0])
    >>> north = WaypointTrajectory("own", t, np.array([[0, 0, 0], [3000, 0, 0.0]]),
    ...                            np.array([[50, 0, 0], [50, 0, 0.0]]), "euclidean")
    >>> east = WaypointTrajectory("intruder", t, np.array([[0, 0, 0], [0, 3000, 0.0]]),
    ...                           np.array([[0, 50, 0], [0, 50, 0.0]]), "euclidean")
    >>> enc = pair_encounter(north, east, hmd=150.0, vmd=30.0, t_cpa=30.0,
    ...                      approach_angle=np.pi)  # head-on
    >>> np.round(enc.intruder.position(30.0), 6).tolist()  # 150 m to the right, 30 m above
    [1500.0, 150.0, -30.0]
    >>> round(enc.own_speed, 3), round(enc.relative_speed, 3)
    (50.0, 100.0)
    """
    check_instance("own", own, WaypointTrajectory, "a WaypointTrajectory")
    check_instance("intruder", intruder, WaypointTrajectory, "a WaypointTrajectory")
    hmd = real_number("hmd", hmd, nonneg=True)
    vmd = real_number("vmd", vmd)
    t_cpa = real_number("t_cpa", t_cpa)
    side = check_choice("side", side, ("right", "left"))
    if approach_angle is not None:
        approach_angle = real_number("approach_angle", approach_angle)
    for name, tr in (("own", own), ("intruder", intruder)):
        lo, hi = float(tr.t[0]), float(tr.t[-1])
        if not lo <= t_cpa <= hi:
            raise InvalidParameterError(
                "t_cpa", t_cpa, f"must lie within the {name} trajectory's times, {lo:g}..{hi:g} s"
            )
    own_track = Track(own.t, own.ned)
    v_start = own_track.velocity(float(own.t[0]))
    if not np.any(v_start):
        raise InvalidParameterError(
            "own", own, "must move on its first segment (a Scenario starts with a velocity)"
        )

    # the geometry at t_cpa
    p_o, v_o = _straight_at(own, t_cpa)
    q, w = _straight_at(intruder, t_cpa)
    chi_o = math.atan2(v_o[1], v_o[0]) if np.hypot(v_o[0], v_o[1]) > 0 else 0.0
    if approach_angle is None:
        phi = 0.0
    else:
        chi_i = math.atan2(w[1], w[0]) if np.hypot(w[0], w[1]) > 0 else chi_o
        phi = approach_angle - (chi_i - chi_o)
        phi = math.atan2(math.sin(phi), math.cos(phi))
    w_turned = _turn(w, phi)
    v_r = (w_turned - v_o)[:2]
    relative_speed = float(np.hypot(v_r[0], v_r[1]))
    right = np.array([-math.sin(chi_o), math.cos(chi_o)])  # the course turned 90 deg clockwise
    if relative_speed > 0:
        u = np.array([v_r[1], -v_r[0]]) / relative_speed
        lean = float(u @ right)
        if lean == 0.0:  # v_r along the course: ahead is right, behind is left
            lean = float(u @ np.array([math.cos(chi_o), math.sin(chi_o)]))
        u = u if lean > 0 else -u
    else:
        u = right
    u = u if side == "right" else -u
    miss = np.array([u[0] * hmd, u[1] * hmd, -vmd])
    shift = p_o + miss - q
    waypoints = _turn(np.asarray(intruder.ned, dtype=float) - q, phi) + q + shift
    t0 = float(own.t[0])
    track = Track(np.asarray(intruder.t, dtype=float) - t0, waypoints)
    speed = float(np.linalg.norm(v_start))
    return PairedEncounter(
        intruder=track,
        own_start=tuple(float(x) for x in own.ned[0]),
        own_velocity=tuple(float(x) + 0.0 for x in v_start),
        own_speed=speed,
        own_heading=math.atan2(v_start[1], v_start[0]),
        t_cpa=t_cpa - t0,
        hmd=hmd,
        vmd=vmd,
        side=side,
        rotation=phi,
        translation=tuple(float(x) for x in shift),
        relative_speed=relative_speed,
        time_offset=t0,
    )
