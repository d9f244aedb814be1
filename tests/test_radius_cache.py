"""The radius batch's solvers and functions, built once per process and cheap to build.

A chunk of more than 64 cases is one NLP whose cost maps one block function over its blocks
(built in milliseconds whatever the chunk's size), and the hot path evaluates its formulas
through fixed-size maps and buffers. These tests check that those pieces give the numbers of
the plain ones: the broadcasting call of each formula bit for bit, the closed form and the
flat one-expression NLP of a chunk to rounding, and that a second call builds nothing.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import ccm_opt
from ccm_opt._casadi import nlp_options, plugin_options
from ccm_opt.models import geometry
from ccm_opt.models.objectives import CLOSED_FORM_RATIO, OBJECTIVES
from ccm_opt.optimize import radius

A5 = 5 * ccm_opt.G0


def cases(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(20.0, 70.0, n), rng.uniform(200.0, 1000.0, n)


def bounds(v, dd, ro=50.0, am=A5):
    """Eq. 6.13 written out: R_min = max(r_obstacle, V^2/a_max), R_max = -k + sqrt(k^2 + dd^2)."""
    k = v**2 / am
    return np.maximum(ro, k), np.minimum(dd, -k + np.sqrt(k**2 + dd**2))


@pytest.mark.parametrize("n", [0, 1, 7, 1024, 2500])
def test_evaluate_is_the_broadcasting_call_bit_for_bit(n):
    # blocks of _EVAL_BLOCK and a padded last block give the same numbers as one map over n
    v, dd = cases(n, seed=n)
    rs = 0.4 * dd
    w = np.zeros(n)
    parts = radius._kkt_parts("thesis")
    got = radius._evaluate(parts, v, dd, 50.0, A5, rs, w)
    want = parts(v, dd, np.full(n, 50.0), np.full(n, A5), rs, w)
    for g, e in zip(got, want, strict=True):
        e = np.asarray(e).reshape(g.shape)
        assert np.array_equal(g, e)
    (cost,) = radius._evaluate(OBJECTIVES["thesis"], v, dd, rs, w)
    assert np.array_equal(cost, np.asarray(OBJECTIVES["thesis"](v, dd, rs, w)).reshape(n))


def test_evaluate_broadcasts_a_scalar_and_never_returns_negative_zero():
    (r2,) = radius._evaluate(geometry.r2, np.array([300.0, 400.0]), 300.0, 0.0)
    # Eq. 4.8: R2 = (dd^2 - R^2) / (2 R); at R = dd it is exactly 0, not -0
    assert r2.tolist() == [0.0, (400.0**2 - 300.0**2) / (2 * 300.0)]
    assert not np.signbit(r2[0])


@pytest.mark.parametrize("objective", ["thesis", "energy"])
def test_a_large_batch_meets_the_closed_form(objective):
    # 10,000 cases: four chunks of 2500, each a mapped block NLP of 2560 variables
    v, dd = cases(10_000, seed=3)
    df = ccm_opt.optimize_radius_batch(v, dd, 50.0, A5, objective=objective)
    lo, hi = bounds(v, dd)
    assert df["feasible"].all()
    want = np.clip(CLOSED_FORM_RATIO[objective] * dd, lo, hi)
    np.testing.assert_allclose(df["r_sphere"], want, rtol=1e-12)
    assert df["status"].astype(str).eq("Solve_Succeeded").all()


def flat_solver(n, key):
    """The chunk's NLP written as one SX expression of n cases (the plain way)."""
    cost_fn = OBJECTIVES["thesis"].casadi.map(n)
    x, p = ca.SX.sym("x", n), ca.SX.sym("p", 4, n)
    f = ca.sum2(cost_fn(p[0, :], p[1, :], x.T * p[1, :], p[2, :]) / p[3, :])
    nlp = {"x": x, "p": ca.vec(p), "f": f}
    return ca.nlpsol("flat", "ipopt", nlp, plugin_options("ipopt", key))


def test_the_block_nlp_is_the_flat_nlp():
    n = 192  # three blocks of 64
    v, dd = cases(n, seed=5)
    w = np.zeros(n)
    lo, hi = bounds(v, dd)
    ref = v**4 / dd**2 * (4.0 + (4.0 / 3.0) ** 2)  # the cost at dd / 2: R2 = 3 dd / 4
    x0 = np.clip(0.3 * dd, lo, hi)
    key = nlp_options("ipopt", radius.NLP_DEFAULTS["ipopt"], {})
    x, status, iters = radius._nlp_chunk(v, dd, w, lo, hi, ref, x0, "thesis", key, 0)
    flat = flat_solver(n, key)
    par = np.vstack([v, dd, w, ref]).T.ravel()
    res = flat(x0=x0 / dd, p=par, lbx=lo / dd, ubx=hi / dd)
    np.testing.assert_allclose(x, np.asarray(res["x"]).ravel() * dd, rtol=1e-13)
    assert set(status) == {flat.stats()["return_status"]}
    assert set(iters) == {flat.stats()["iter_count"]}


def test_the_block_nlp_has_the_diagonal_hessian():
    key = nlp_options("ipopt", radius.NLP_DEFAULTS["ipopt"], {})
    nlp = radius._solver("thesis", 256, key, 0)
    hess = nlp.get_function("nlp_hess_l")
    sp = hess.sparsity_out(hess.n_out() - 1)
    assert sp.nnz() == 256 and sp.is_diag()


def test_a_second_call_builds_nothing():
    v, dd = cases(3000, seed=7)
    ccm_opt.optimize_radius_batch(v, dd, 50.0, A5)
    before = radius._solver.cache_info().misses, radius._mapped.cache_info().misses
    v2, dd2 = cases(2990, seed=8)  # other cases, the same padded chunk sizes
    ccm_opt.optimize_radius_batch(v2, dd2, 50.0, A5)
    after = radius._solver.cache_info().misses, radius._mapped.cache_info().misses
    assert after == before


def test_answers_do_not_depend_on_threads_bit_for_bit():
    v, dd = cases(5000, seed=9)
    one = ccm_opt.optimize_radius_batch(v, dd, 50.0, A5, threads=1)
    two = ccm_opt.optimize_radius_batch(v, dd, 50.0, A5, threads=2)
    num = one.select_dtypes("number").columns
    assert np.array_equal(one[num].to_numpy(), two[num].to_numpy(), equal_nan=True)
    assert one["status"].astype(str).tolist() == two["status"].astype(str).tolist()
