"""Cubics on one interval: the transcription's path and the cubic Hermite interpolant.

Two cubics are read, between two nodes a step ``h`` apart, at ``s`` into the step:

- the path of the optimal trajectory's transcription (:mod:`~ccm_opt.ocp.transcription`),
  whose second derivative is linear on the interval, from ``u0`` to ``u0 + du``: its offset
  (:func:`interval_offset`), slope (:func:`interval_slope`) and second derivative
  (:func:`interval_second`);
- the cubic Hermite interpolant of two samples and their derivatives
  (:func:`hermite_interpolant`), on which a flight is read between its outputs.

Each function is plain arithmetic on its arguments, so it takes numpy arrays (broadcasting
like numpy) and CasADi symbols alike: the transcription's constraints and the samples read
from its solution are the same expressions.
"""

from __future__ import annotations

__all__ = ["hermite_interpolant", "interval_offset", "interval_second", "interval_slope"]


def interval_offset(y0, q0, u0, du, h, s):
    """The offset of the cubic whose second derivative is linear on the interval.

    Parameters
    ----------
    y0, q0, u0 : float, ndarray or casadi.SX
        Offset, slope and second derivative at the interval's start.
    du : float, ndarray or casadi.SX
        Change of the second derivative over the interval, ``u1 - u0``.
    h : float or casadi.SX
        Length of the interval (> 0).
    s : float, ndarray or casadi.SX
        Distance into the interval, ``0 <= s <= h``.

    Returns
    -------
    float, ndarray or casadi.SX
        ``y(s)``, broadcast over the arguments.

    Notes
    -----
    With ``y''(s) = u0 + s du / h``, integrated twice from ``y(0) = y0``, ``y'(0) = q0``:

    .. math::

        y(s) = y_0 + s q_0 + \\frac{s^2}{2} u_0 + \\frac{s^3}{6 h} \\Delta u

    (the transcription's dynamics ``y'' = u`` met exactly for ``u`` piecewise linear).

    Examples
    --------
    >>> from ccm_opt.models.hermite import interval_offset
    >>> interval_offset(0.0, 0.0, 0.0, 6.0, 1.0, 1.0)  # y = s**3, y'' = 6 s
    1.0
    """
    return y0 + s * q0 + s**2 * u0 / 2 + s**3 * du / (6 * h)


def interval_slope(q0, u0, du, h, s):
    """The slope of the cubic of :func:`interval_offset`.

    Parameters
    ----------
    q0, u0 : float, ndarray or casadi.SX
        Slope and second derivative at the interval's start.
    du : float, ndarray or casadi.SX
        Change of the second derivative over the interval, ``u1 - u0``.
    h : float or casadi.SX
        Length of the interval (> 0).
    s : float, ndarray or casadi.SX
        Distance into the interval, ``0 <= s <= h``.

    Returns
    -------
    float, ndarray or casadi.SX
        ``y'(s)``, broadcast over the arguments.

    Notes
    -----
    .. math::

        y'(s) = q_0 + s u_0 + \\frac{s^2}{2 h} \\Delta u

    Examples
    --------
    >>> from ccm_opt.models.hermite import interval_slope
    >>> interval_slope(0.0, 0.0, 6.0, 1.0, 1.0)  # y = s**3: y' = 3 s**2
    3.0
    """
    return q0 + s * u0 + s**2 * du / (2 * h)


def interval_second(u0, du, h, s):
    """The second derivative of the cubic of :func:`interval_offset`, linear on the interval.

    Parameters
    ----------
    u0 : float, ndarray or casadi.SX
        Second derivative at the interval's start.
    du : float, ndarray or casadi.SX
        Its change over the interval, ``u1 - u0``.
    h : float or casadi.SX
        Length of the interval (> 0).
    s : float, ndarray or casadi.SX
        Distance into the interval, ``0 <= s <= h``.

    Returns
    -------
    float, ndarray or casadi.SX
        ``y''(s) = u0 + s du / h``.

    Examples
    --------
    >>> from ccm_opt.models.hermite import interval_second
    >>> interval_second(1.0, 2.0, 4.0, 2.0)
    2.0
    """
    return u0 + s * du / h


def hermite_interpolant(p0, v0, p1, v1, h, s):
    """The cubic Hermite interpolant of two samples and their derivatives.

    Parameters
    ----------
    p0, p1 : float, ndarray or casadi.SX
        Values at the step's start and end.
    v0, v1 : float, ndarray or casadi.SX
        Their derivatives with respect to the step's parameter (a time, or an along-track
        position).
    h : float, ndarray or casadi.SX
        Length of the step in that parameter (> 0).
    s : float, ndarray or casadi.SX
        Fraction of the step, ``0 <= s <= 1``.

    Returns
    -------
    float, ndarray or casadi.SX
        ``p(s)``, broadcast over the arguments.

    Notes
    -----
    .. math::

        p(s) = h_{00}(s) p_0 + h_{10}(s) h v_0 + h_{01}(s) p_1 + h_{11}(s) h v_1

    with :math:`h_{00} = 2 s^3 - 3 s^2 + 1`, :math:`h_{10} = s^3 - 2 s^2 + s`,
    :math:`h_{01} = -2 s^3 + 3 s^2` and :math:`h_{11} = s^3 - s^2`: the cubic with ``p(0) =
    p0``, ``p(1) = p1`` and derivatives ``h v0``, ``h v1`` in ``s``. Its error on a smooth
    path is at most ``h**4 / 384 max |p''''|``.

    Examples
    --------
    >>> from ccm_opt.models.hermite import hermite_interpolant
    >>> hermite_interpolant(0.0, 0.0, 1.0, 3.0, 1.0, 0.5)  # p = s**3
    0.125
    """
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
