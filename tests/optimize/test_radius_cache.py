"""The radius batch's solvers and functions, built once per process and cheap to build.

A chunk of more than 64 cases is one NLP whose cost maps one block function over its blocks
(built in milliseconds whatever the chunk's size), and the hot path evaluates its formulas
through the numeric call of SymbolicFunction (fixed-size maps and buffers). These tests check
that those pieces give the numbers of the plain ones: the numeric call against CasADi's own
call of the mapped function bit for bit, the closed form and the flat one-expression NLP of a
chunk to rounding, and that a second call builds nothing. Then the compiled path: the cache
of compiled libraries (keyed, rebuilt when corrupt, the directory's override, the warnings
when no compiler works) on tiny functions in a temporary directory, and compiled against
uncompiled answers.
"""

from __future__ import annotations

import ctypes
import os
import warnings

import casadi as ca
import numpy as np
import pytest

import ccm_opt
from ccm_opt import _cache, _casadi
from ccm_opt._cache import cached_library
from ccm_opt._casadi import SymbolicFunction, nlp_options, plugin_options
from ccm_opt.models import geometry, kinematics
from ccm_opt.models.objectives import CLOSED_FORM_RATIO, OBJECTIVES
from ccm_opt.optimize import joint, radius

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


def maps_built():
    return sum(len(fn._maps) for obj in OBJECTIVES for fn in radius._hot_formulas(obj))


def test_a_second_call_builds_nothing():
    v, dd = cases(3000, seed=7)
    ccm_opt.optimize_radius_batch(v, dd, 50.0, A5)
    before = radius._solver.cache_info().misses, maps_built()
    v2, dd2 = cases(2990, seed=8)  # other cases, the same padded chunk sizes
    ccm_opt.optimize_radius_batch(v2, dd2, 50.0, A5)
    after = radius._solver.cache_info().misses, maps_built()
    assert after == before


def test_answers_do_not_depend_on_threads_bit_for_bit():
    v, dd = cases(5000, seed=9)
    one = ccm_opt.optimize_radius_batch(v, dd, 50.0, A5, threads=1)
    two = ccm_opt.optimize_radius_batch(v, dd, 50.0, A5, threads=2)
    num = one.select_dtypes("number").columns
    assert np.array_equal(one[num].to_numpy(), two[num].to_numpy(), equal_nan=True)
    assert one["status"].astype(str).tolist() == two["status"].astype(str).tolist()


# --------------------------------------------------------------------------------------------
# the numeric call of SymbolicFunction against CasADi's own call of the mapped function


def casadi_call(fn, *columns):
    """The plain way: DM matrices (a k x n matrix per k-vector input), one map over n."""
    n = columns[0].shape[0]
    args = [ca.DM(c.T) if c.ndim == 2 else ca.DM(c.reshape(1, n)) for c in columns]
    res = fn.casadi.map(n)(*args) if n > 1 else fn.casadi(*args)
    res = [res] if len(fn.output_names) == 1 else res
    out = []
    for r, (rows, cols) in zip(res, fn.output_shapes, strict=True):
        per = np.asarray(r).reshape(rows, n, cols).transpose(1, 0, 2)
        out.append(per.reshape((n, rows, cols) if cols > 1 else ((n, rows) if rows > 1 else n)))
    return out


@pytest.mark.parametrize("n", [1, 7, 64, 65, 1024, 2500])
@pytest.mark.parametrize(
    "fn, make",
    [
        (
            geometry.maneuver,
            lambda rng, n: [
                rng.uniform(20, 70, n),
                rng.uniform(200, 900, n),
                rng.uniform(60, 190, n),
                rng.uniform(0, 40, n),
            ],
        ),
        (
            radius._kkt_parts("energy"),
            lambda rng, n: [
                rng.uniform(20, 70, n),
                rng.uniform(200, 900, n),
                np.full(n, 50.0),
                np.full(n, A5),
                rng.uniform(60, 190, n),
                np.zeros(n),
            ],
        ),
        (kinematics.path_curvature, None),
        (kinematics.body_to_ned, None),
        (joint._parts("energy"), None),  # a vector input; sparse matrix outputs
    ],
)
def test_the_numeric_call_is_casadis_call_bit_for_bit(fn, make, n):
    rng = np.random.default_rng(n)
    if make is None:  # any inputs of the declared sizes (vectors as (n, k) arrays)
        cols = [
            rng.uniform(-1.5, 1.5, (n, s)) if s > 1 else rng.uniform(-1.5, 1.5, n)
            for s in fn.input_sizes
        ]
    else:
        cols = make(rng, n)
    got = fn(*cols)
    got = got if isinstance(got, tuple) else (got,)
    for g, e in zip(got, casadi_call(fn, *cols), strict=True):
        assert np.array_equal(np.asarray(g), e + 0.0, equal_nan=True)


# --------------------------------------------------------------------------------------------
# the cache of compiled libraries, on tiny functions in a temporary directory


def tiny(name="tiny_fn", scale=2.0):
    """A small formula: vector and scalar inputs, a scalar and a 2-vector output."""

    def build(a, v):
        return [scale * ca.sqrt(a) + ca.sum1(v**2), ca.vertcat(ca.sin(a) * v[0], a / v[1])]

    return SymbolicFunction(name, [("a", 1), ("v", 2)], [("s", (1, 1)), ("w", (2, 1))], build)


def tiny_source(name="tiny_c", body="return 0;"):
    return f"int {name}(void) {{ {body} }}\n"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setattr(_cache, "_UNFOUND", set())  # the missing compiler said afresh
    monkeypatch.setenv("CCM_OPT_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_the_cache_directory_and_its_override(tmp_path, monkeypatch):
    monkeypatch.setenv("CCM_OPT_CACHE_DIR", str(tmp_path / "mine"))
    assert _cache.cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("CCM_OPT_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert _cache.cache_dir() == tmp_path / "xdg" / "ccm_opt"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert _cache.cache_dir() == tmp_path / "home" / ".cache" / "ccm_opt"
    lib = _cache.library_dir()
    assert lib.parent == _cache.cache_dir()
    assert lib.name == f"casadi-{ca.__version__}_ccm_opt-{ccm_opt.__version__}"


def test_a_library_is_keyed_by_its_source_and_built_once(cache):
    assert _cache.cached_library("tiny_c", tiny_source(), build=False) is None
    assert not cache.exists()  # a look-up writes nothing
    first = _cache.cached_library("tiny_c", tiny_source())
    assert first is not None and first.parent == _cache.library_dir()
    stamp = first.stat().st_mtime_ns
    again = _cache.cached_library("tiny_c", tiny_source(), build=False)
    assert again == first and first.stat().st_mtime_ns == stamp  # found, not rebuilt
    other = _cache.cached_library("tiny_c", tiny_source(body="return 1;"))
    assert other is not None and other != first
    # a key stands for the source: the source is not generated when the key is found
    keyed = _cache.cached_library("tiny_c", tiny_source, key="recipe 1")
    calls = []
    found = _cache.cached_library("tiny_c", lambda: calls.append(1) or "", key="recipe 1")
    assert found == keyed and calls == []
    # no temporary file is left beside the libraries: three libraries and their digests
    assert sorted(p.suffix for p in first.parent.iterdir()) == sorted([".sha256", ".so"] * 3)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "digest"])
def test_a_corrupt_library_is_rebuilt_with_a_warning_never_trusted(cache, damage):
    path = _cache.cached_library("tiny_c", tiny_source())
    good = path.read_bytes()
    # the damaged file replaces the library (a new file, as another process's write would
    # leave it): overwriting in place a library this process has mapped crashes it (SIGBUS)
    damaged = path.with_name(path.name + ".damaged")
    if damage == "garbage":
        damaged.write_bytes(b"not a library")
        os.replace(damaged, path)
    elif damage == "truncated":
        damaged.write_bytes(good[: len(good) // 3])
        os.replace(damaged, path)
    else:
        path.with_suffix(".sha256").write_text("0" * 64)
    with pytest.warns(_cache.CacheWarning, match="is not used"):
        assert _cache.cached_library("tiny_c", tiny_source(), build=False) is None
    assert not path.exists()  # deleted, not left to be trusted later
    path.write_bytes(b"not a library either")
    with pytest.warns(_cache.CacheWarning, match="rebuilt"):
        rebuilt = _cache.cached_library("tiny_c", tiny_source())
    assert rebuilt == path and path.read_bytes() != b"not a library either"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _cache.cached_library("tiny_c", tiny_source(), build=False) == path


def test_a_missing_compiler_warns_and_the_function_runs_uncompiled(cache, monkeypatch):
    monkeypatch.setenv("CC", "no-such-c-compiler")
    fn = tiny("tiny_nocc")
    with pytest.warns(_cache.CacheWarning, match="no C compiler"):
        assert fn.compile() is False
    a = np.linspace(1.0, 4.0, 300)
    v = np.column_stack([a, a + 1.0])
    s, w = fn(a, v)
    np.testing.assert_array_equal(s, 2.0 * np.sqrt(a) + (a**2 + (a + 1.0) ** 2))
    assert w.shape == (300, 2)


def test_cc_is_a_command_line_with_arguments(cache, monkeypatch):
    # CC="gcc -m64" is a program and its first argument, as make reads it, not a file name
    if _cache._compiler() is None:
        pytest.skip("no C compiler")
    program = os.path.basename(_cache._compiler()[0])
    monkeypatch.setenv("CC", f"{program} -DTINY_BODY=7")
    assert _cache._compiler()[1:] == ["-DTINY_BODY=7"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        path = _cache.cached_library("tiny_c", tiny_source(body="return TINY_BODY;"))
    assert path is not None and ctypes.CDLL(str(path)).tiny_c() == 7
    monkeypatch.setenv("CC", "no-such-c-compiler -m64")
    assert _cache._compiler() is None


def test_a_missing_compiler_is_said_once_per_process(cache, monkeypatch):
    # radius.compile_radius_nlps() asks for 222 libraries: one warning says it, and no source is
    # made
    monkeypatch.setenv("CC", "no-such-c-compiler")
    made = []
    with pytest.warns(_cache.CacheWarning) as caught:
        for k in range(5):
            source = lambda k=k: made.append(k) or tiny_source(f"many_{k}")  # noqa: E731
            assert _cache.cached_library(f"many_{k}", source, key=f"recipe {k}") is None
        assert tiny("tiny_once").compile() is False
    assert len(caught) == 1 and made == []
    assert "CC='no-such-c-compiler' names no program" in str(caught[0].message)
    monkeypatch.setenv("CC", "another-missing-compiler")  # another setting: said again
    with pytest.warns(_cache.CacheWarning, match="another-missing-compiler") as caught:
        assert _cache.cached_library("many_0", tiny_source("many_0")) is None
    assert len(caught) == 1


def test_radius_compile_without_a_compiler_warns_once(cache, monkeypatch):
    monkeypatch.setenv("CC", "no-such-c-compiler")
    with pytest.warns(_cache.CacheWarning) as caught:
        assert radius.compile_radius_nlps(["energy"], batch_sizes=[100, 3000], threads=2) == 0
    assert [str(w.message)[:19] for w in caught] == ["no C compiler found"]


@pytest.mark.parametrize("how", ["refused", "chmod"])
def test_a_read_only_cache_says_the_library_stays(cache, monkeypatch, how):
    # A cache the user cannot write (another user's, a read-only mount) keeps a damaged
    # library: the warning says so, instead of calling it deleted. Root deletes in a folder
    # of mode 0o555, so "refused" has the file system's own error raised for every user.
    path = _cache.cached_library("tiny_c", tiny_source())
    path.with_suffix(".sha256").write_text("0" * 64)

    def refuse(self, missing_ok=False):
        raise PermissionError(13, "Permission denied", str(self))

    with monkeypatch.context() as patch:
        if how == "refused":
            patch.setattr(type(path), "unlink", refuse)
        elif os.geteuid() == 0:
            pytest.skip("root deletes files in a read-only folder")
        else:
            path.parent.chmod(0o555)
        try:
            for build in (False, True):
                with pytest.warns(_cache.CacheWarning) as caught:
                    assert _cache.cached_library("tiny_c", tiny_source(), build=build) is None
                (message,) = [str(w.message) for w in caught]
                assert "cannot be deleted (Permission denied" in message
                assert "stays, unused" in message
                assert "is deleted" not in message and "rebuilt" not in message
                assert path.exists()
        finally:
            path.parent.chmod(0o755)
    with pytest.warns(_cache.CacheWarning, match="it is deleted, and the functions run"):
        assert _cache.cached_library("tiny_c", tiny_source(), build=False) is None
    assert not path.exists()


def test_a_library_without_the_callers_symbols_is_not_used(cache, monkeypatch):
    # the right digest, the wrong functions (built under the key from another source): used
    # as a corrupt library is, never an error. (Rebuilt, the right one serves the next
    # process: this one keeps the wrong one mapped under the same path.)
    seen = {}

    def spy(name, source, **options):
        seen.update(name=name, key=options["key"])
        return cached_library(name, source, **options)

    monkeypatch.setattr(_casadi, "cached_library", spy)
    fn = tiny("tiny_sym")
    assert fn.compile(build=False) is False  # nothing cached, nothing said
    if _cache.cached_library(seen["name"], tiny_source(), key=seen["key"]) is None:
        pytest.skip("no working C compiler")
    with pytest.warns(_cache.CacheWarning, match=f"does not hold {seen['name']}, .*which"):
        assert fn.compile(build=False) is False
    assert not list(_cache.library_dir().glob(f"{seen['name']}-*"))  # deleted
    a = np.linspace(1.0, 4.0, 300)
    v = np.column_stack([a, a + 1.0])
    np.testing.assert_array_equal(fn(a, v)[0], 2.0 * np.sqrt(a) + (a**2 + v[:, 1] ** 2))
    # the check itself, on a library that holds its symbol and one that does not
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _cache.cached_library("tiny_c", tiny_source(), symbols=["tiny_c"]) is not None
    with pytest.warns(_cache.CacheWarning, match="does not hold absent_fn"):
        assert (
            _cache.cached_library("tiny_c", tiny_source(), symbols=["absent_fn"], build=False)
            is None
        )


def test_a_failing_compiler_warns_and_gives_none(cache):
    with pytest.warns(_cache.CacheWarning, match="compiling broken_c failed"):
        assert _cache.cached_library("broken_c", "int broken_c(void) { return }") is None
    assert not list(_cache.library_dir().glob("broken_c*"))


def test_compiled_and_uncompiled_formulas_are_equal(cache):
    # Bit for bit: the compiled code performs the same operations in the same order as
    # CasADi's virtual machine, with the same libm, and without fused multiply-adds
    # (-ffp-contract=off); so the tolerance is zero.
    rng = np.random.default_rng(4)
    a = rng.uniform(0.1, 9.0, 2500)
    v = rng.uniform(-3.0, 3.0, (2500, 2))
    plain = tiny("tiny_cmp")(a, v)
    fn = tiny("tiny_cmp")
    if not fn.compile():
        pytest.skip("no working C compiler")
    assert fn._compiled_map() is not None
    compiled = fn(a, v)
    for p, c in zip(plain, compiled, strict=True):
        assert np.array_equal(p, c)
    # every block size of the library, and the padded last block (7 = 4 + 3 padded to 4)
    for n in (4, 7, 16, 300, 1300):
        for p, c in zip(tiny("tiny_cmp")(a[:n], v[:n]), fn(a[:n], v[:n]), strict=True):
            assert np.array_equal(p, c[:n]) and len(c) == n
    # a fresh object (a new process) finds the library without being asked
    assert tiny("tiny_cmp")._compiled_map() is not None


@pytest.fixture
def clean_solvers():
    radius._solver.cache_clear()
    radius._nlp_library.cache_clear()
    yield
    radius._solver.cache_clear()
    radius._nlp_library.cache_clear()


def test_compiled_and_uncompiled_nlps_give_the_same_answers(cache, clean_solvers):
    # To rounding, rtol 1e-12: the compiled NLP sums its cost over cases, not over blocks of
    # 64, so its cost differs in the last bits and Ipopt's iterates may too; the polish then
    # takes each radius to the same fixed point to a few rounding units (1e-12 is far below
    # the 1e-7 relative accuracy the certificate asks of an active bound).
    v, dd = cases(8, seed=11)
    plain = ccm_opt.optimize_radius_batch(
        v, dd, 50.0, A5, objective="energy_time", time_weight=5.0
    )
    if radius._nlp_library("energy_time", 8, build=True) is None:
        pytest.skip("no working C compiler")
    radius._nlp_library.cache_clear()
    radius._solver.cache_clear()
    key = nlp_options("ipopt", radius.NLP_DEFAULTS["ipopt"], {})
    assert radius._solver("energy_time", 8, key).get_function("nlp_hess_l").class_name() == (
        "External"
    )
    compiled = ccm_opt.optimize_radius_batch(
        v, dd, 50.0, A5, objective="energy_time", time_weight=5.0
    )
    np.testing.assert_allclose(compiled["r_sphere"], plain["r_sphere"], rtol=1e-12)
    np.testing.assert_allclose(compiled["cost"], plain["cost"], rtol=1e-12)
    assert compiled["status"].astype(str).tolist() == plain["status"].astype(str).tolist()
