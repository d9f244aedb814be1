"""The replay's settings: the integration knobs, their defaults and their limits.

:class:`ReplaySettings` holds the knobs of the integration (the ``casadi.integrator``
plugin and its options, the output step, the switch tolerance, the sample limit), checked
once when it is made; :func:`~ccm_opt.sim.replay.simulate` takes it whole
(``settings=``) or field by field, as its keywords.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..._casadi import check_integrator
from ..._validation import check_choice, real_number, whole_number
from ...errors import InvalidParameterError

__all__ = [
    "CALL_BUDGET",
    "DEFAULT_INTEGRATOR_OPTIONS",
    "MAX_SAMPLES",
    "SIMULATE_KEYWORDS",
    "ReplaySettings",
]

DEFAULT_INTEGRATOR_OPTIONS = {
    "cvodes": {
        "abstol": 1e-10,
        "reltol": 1e-10,
        "linear_multistep_method": "adams",
        "nonlinear_solver_iteration": "functional",
    },
    "idas": {"abstol": 1e-10, "reltol": 1e-10},
    "rk": {"number_of_finite_elements": 4},
    "collocation": {"number_of_finite_elements": 2, "interpolation_order": 4},
}
"""Options used for each integrator method unless overridden. The point mass is not stiff, so
CVODES runs its Adams method with functional iteration (no Jacobian). A vehicle model that
declares itself ``stiff`` (a lag faster than :data:`~ccm_opt.sim.vehicles.STIFF_TIME_CONSTANT`)
is integrated by CVODES with BDF and Newton iteration instead (``linear_multistep_method="bdf",
nonlinear_solver_iteration="newton"`` over these; IDAS is BDF already); options given to
:func:`simulate` override either. What the integrator prints when it fails (SUNDIALS's
message, CasADi's dump of the call's inputs) goes into the flight's ``detail``, not stderr."""

_STIFF_OPTIONS = {
    "cvodes": {"linear_multistep_method": "bdf", "nonlinear_solver_iteration": "newton"},
}

MAX_SAMPLES = 10_000_000
"""Most output samples a replay makes unless ``simulate(..., max_samples=...)`` raises it:
``t_final / dt + 1`` is checked against it before anything is allocated (ten million samples
of position and velocity, with their derived arrays, take about 2 GB)."""

CALL_BUDGET = 1000
"""Integrator calls a replay may make beyond two per full output grid (``t_final / dt``
samples in calls of at most 1792 steps); a replay that needs more ends with the status
``"Guidance_Stalled"`` instead of looping. A regular replay makes a few dozen."""

SIMULATE_KEYWORDS = (
    "scenario",
    "maneuver",
    "t_final",
    "dt",
    "form",
    "guidance_rate",
    "method",
    "event_tol",
    "elevation_band",
    "settle_tol",
    "guidance",
    "max_samples",
    "transition",
    "sensor",
    "settings",
)
"""The parameters of :func:`~ccm_opt.sim.replay.simulate`; any other keyword is an option of
the integrator."""

_METHODS = tuple(DEFAULT_INTEGRATOR_OPTIONS)


@dataclass(frozen=True)
class ReplaySettings:
    """The integration knobs of a replay, checked once when made.

    Parameters
    ----------
    dt : float, default 0.01
        Output step [s]. Switches are located independently of it.
    method : {"cvodes", "idas", "rk", "collocation"}, default "cvodes"
        The ``casadi.integrator`` plugin.
    event_tol : float, default 1e-10
        Tolerance on the time of each switch [s].
    max_samples : int, default :data:`MAX_SAMPLES`
        Most output samples (``t_final / dt + 1``) the replay may make, and most updates of a
        rated sensor (``t_final * sensor.rate + 1``), checked before any work.
    integrator_options : dict, default {}
        Options of the plugin (e.g. ``abstol``, ``reltol``), merged over
        :data:`DEFAULT_INTEGRATOR_OPTIONS`; list values are fine.

    Raises
    ------
    InvalidParameterError
        For a step, tolerance or sample limit that is not a positive number, an unknown
        method, or a bad option value.
    TypeError
        For an option the plugin does not have.

    Examples
    --------
    >>> from ccm_opt.sim.replay import ReplaySettings
    >>> s = ReplaySettings(dt=0.005, reltol=1e-12)
    >>> s.dt, s.options()["reltol"], s.options()["abstol"]
    (0.005, 1e-12, 1e-10)
    """

    dt: float = 0.01
    """Output step [s]."""
    method: str = "cvodes"
    """The ``casadi.integrator`` plugin, one of :data:`DEFAULT_INTEGRATOR_OPTIONS`."""
    event_tol: float = 1e-10
    """Tolerance on the time of each switch [s]."""
    max_samples: int = MAX_SAMPLES
    """Most output samples (and most sensor updates) a replay may make."""
    integrator_options: dict = field(default_factory=dict)
    """The plugin's options given, merged over the method's defaults by :meth:`options`."""

    def __init__(
        self,
        dt: float = 0.01,
        method: str = "cvodes",
        event_tol: float = 1e-10,
        max_samples: int = MAX_SAMPLES,
        **integrator_options,
    ) -> None:
        set_ = object.__setattr__
        set_(self, "dt", real_number("dt", dt, positive=True))
        check_choice("method", method, _METHODS)
        set_(self, "method", method)
        set_(self, "event_tol", real_number("event_tol", event_tol, positive=True))
        set_(self, "max_samples", whole_number("max_samples", max_samples))
        set_(self, "integrator_options", dict(integrator_options))
        check_integrator(method, self.options(), function="simulate", keywords=SIMULATE_KEYWORDS)

    def options(self, stiff: bool = False) -> dict:
        """The options CasADi is given: the method's defaults, for a ``stiff`` vehicle model
        BDF with Newton iteration over them (CVODES), and the options given over both.

        Parameters
        ----------
        stiff : bool, default False
            Whether the vehicle model is stiff
            (:attr:`~ccm_opt.sim.vehicles.VehicleDynamics.stiff`).

        Returns
        -------
        dict
        """
        stiff_options = _STIFF_OPTIONS.get(self.method, {}) if stiff else {}
        return {
            **DEFAULT_INTEGRATOR_OPTIONS[self.method],
            **stiff_options,
            **self.integrator_options,
        }

    def options_key(self, stiff: bool = False) -> tuple:
        """The options as a hashable key (the integrators' cache key)."""
        return check_integrator(
            self.method, self.options(stiff), function="simulate", keywords=SIMULATE_KEYWORDS
        )

    def check_samples(self, t_final: float, rate, default: bool, sensor=None) -> None:
        """Refuse a replay whose output grid, or whose sensor's updates (``t_final * rate +
        1``, each asked at its own state), exceed :attr:`max_samples`, before any allocation.

        Parameters
        ----------
        t_final : float
            End time [s].
        rate : float or None
            The guidance loop's rate [Hz] (the output step then divides its period).
        default : bool
            Whether ``t_final`` is the default one (said in the message).
        sensor : SensorModel, optional
            The sensor, whose ``rate`` is checked too.

        Raises
        ------
        InvalidParameterError
            Naming ``t_final`` or ``sensor.rate`` and the samples it would make.
        """
        dt, max_samples = self.dt, self.max_samples
        step = dt if rate is None else 1.0 / (rate * max(1, round(1.0 / (rate * dt))))
        samples = t_final / step + 1
        which = " (the default, 2 t_cpa + 2 dd / V)" if default else ""
        if samples > max_samples:
            raise InvalidParameterError(
                "t_final",
                t_final,
                f"needs {samples:.4g} output samples{which} at dt={step:g} s, above the limit "
                f"max_samples={max_samples:,}; raise dt or max_samples",
            )
        sensor_rate = None if sensor is None else sensor.rate
        if sensor_rate is not None and t_final * sensor_rate + 1 > max_samples:
            raise InvalidParameterError(
                "sensor.rate",
                sensor_rate,
                f"makes {t_final * sensor_rate + 1:.4g} sensor updates in t_final={t_final:g} s"
                f"{which}, above the limit max_samples={max_samples:,}; lower the rate or raise "
                "max_samples",
            )
