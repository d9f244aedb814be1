"""Encounter models in TOML files: the layout read into the scipy marginals it describes,
written back and read again to the same sample, and every bad key refused by name."""

import dataclasses
import math

import numpy as np
import pytest
import tomli_w
from scipy import stats

from ccm_opt.errors import InvalidParameterError
from ccm_opt.studies.safety.encounter_model import EncounterModel, Proposal
from ccm_opt.studies.safety.model_file import read_model, read_proposal, write_model

LAYOUT = {
    "turn_probability": 0.1,
    "vertical_change_probability": 0.0,
    "turn_duration": 8.0,
    "wind": [3.0, -2.0, 0.0],
    "r_sphere": 180.0,
    "detection_distance": 700.0,
    "a_max": math.inf,
    "t_cpa": 45,
    "own_speed": {"distribution": "truncnorm", "loc": 25, "scale": 5, "low": 12, "high": 40},
    "intruder_speed": {"distribution": "lognorm", "s": 0.25, "scale": 30.0},
    "hmd": {"distribution": "normal", "loc": 0, "scale": 250},
    "vmd": {"distribution": "uniform", "low": -90.0, "high": 90.0},
    "turn_start": {"distribution": "lognorm", "s": 0.5, "scale": 20.0, "loc": 1.0},
    "proposal": {"vmd": {"distribution": "normal", "loc": 0, "scale": 30}},
}

# the same model written with scipy's own parameters
EXPECTED = EncounterModel(
    turn_probability=0.1,
    vertical_change_probability=0.0,
    turn_duration=8.0,
    wind=(3.0, -2.0, 0.0),
    r_sphere=180.0,
    detection_distance=700.0,
    a_max=math.inf,
    t_cpa=45.0,
    own_speed=stats.truncnorm((12 - 25) / 5, (40 - 25) / 5, loc=25, scale=5),
    intruder_speed=stats.lognorm(0.25, scale=30.0),
    hmd=stats.norm(0, 250),
    vmd=stats.uniform(loc=-90.0, scale=180.0),
    turn_start=stats.lognorm(0.5, loc=1.0, scale=20.0),
)


def _write(folder, data, name="model.toml"):
    path = folder / name
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def _same_model(a: EncounterModel, b: EncounterModel) -> None:
    """Every field equal, a distribution's by its quantiles (not by how it was written)."""
    x = np.linspace(0.01, 0.99, 7)
    for f in dataclasses.fields(EncounterModel):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if hasattr(va, "ppf"):
            assert va.dist.name == vb.dist.name, f.name
            np.testing.assert_allclose(va.ppf(x), vb.ppf(x), rtol=1e-12, err_msg=f.name)
        else:
            assert va == vb, f.name


def _same_sample(a: EncounterModel, b: EncounterModel, proposal=None, q=None) -> None:
    sa = a.sample(64, seed=11, method="random", proposal=proposal)
    sb = b.sample(64, seed=11, method="random", proposal=q)
    columns = sa.parameters.columns.drop("status")
    np.testing.assert_allclose(
        sa.parameters[columns].to_numpy(float), sb.parameters[columns].to_numpy(float), rtol=1e-12
    )
    np.testing.assert_allclose(sa.weights, sb.weights, rtol=1e-9)


def test_the_layout_reads_as_the_scipy_marginals_it_names(tmp_path):
    path = _write(tmp_path, LAYOUT)
    model = read_model(path)
    assert model.parameters == EXPECTED.parameters
    assert model.t_cpa == 45.0 and model.a_max == math.inf and model.wind == (3.0, -2.0, 0.0)
    _same_model(model, EXPECTED)
    proposal = read_proposal(path)
    assert proposal.names == ("vmd",)
    _same_sample(model, EXPECTED, proposal, Proposal(vmd=stats.norm(0, 30)))


def test_a_truncated_normal_keeps_its_bounds_in_the_parameters_unit(tmp_path):
    model = read_model(_write(tmp_path, {"own_speed": LAYOUT["own_speed"]}))
    assert tuple(model.own_speed.support()) == pytest.approx((12.0, 40.0), rel=1e-12)
    assert model.own_speed.pdf(25.0) == pytest.approx(
        stats.norm.pdf(0) / 5 / (stats.norm.cdf(3) - stats.norm.cdf(-2.6)), rel=1e-12
    )


def test_a_file_without_a_proposal_has_none(tmp_path):
    assert read_proposal(_write(tmp_path, {"t_cpa": 30.0})) is None


@pytest.mark.parametrize(
    "model",
    [EXPECTED, EncounterModel(), EncounterModel(hmd=40.0, turn_probability=1.0)],
    ids=["file-layout", "defaults", "fixed"],
)
def test_written_and_read_back_the_model_samples_the_same(tmp_path, model):
    proposal = Proposal(vmd=stats.norm(0, 30)) if not isinstance(model.vmd, float) else None
    path = write_model(model, tmp_path / "model.toml", proposal=proposal)
    back = read_model(path)
    _same_model(back, model)
    q = read_proposal(path)
    _same_sample(model, back, proposal, q)


def test_a_family_without_a_toml_form_is_refused_before_writing(tmp_path):
    model = EncounterModel(hmd=stats.laplace(0, 100))
    with pytest.raises(InvalidParameterError) as err:
        write_model(model, tmp_path / "model.toml")
    assert err.value.parameter == "hmd"
    assert not (tmp_path / "model.toml").exists()


@pytest.mark.parametrize(
    ("data", "parameter", "said"),
    [
        ({"speed_kts": 50}, "speed_kts", "unknown key"),
        ({"hmd": {"distribution": "cauchy", "loc": 0}}, "hmd.distribution", "unknown distrib"),
        ({"hmd": {"loc": 0, "scale": 1}}, "hmd.distribution", "missing"),
        ({"hmd": {"distribution": "normal", "loc": 0}}, "hmd.scale", "missing"),
        ({"hmd": {"distribution": "normal", "loc": 0, "scale": 1, "low": 0}}, "hmd.low", "key"),
        ({"hmd": {"distribution": "normal", "loc": 0, "scale": -1}}, "hmd.scale", "positive"),
        ({"hmd": {"distribution": "normal", "loc": "0", "scale": 1}}, "hmd.loc", "table [hmd]"),
        ({"vmd": {"distribution": "uniform", "low": 5, "high": 5}}, "vmd.high", "exceed"),
        ({"t_cpa": {"distribution": "uniform", "low": -5, "high": 5}}, "t_cpa", "lowest"),
        ({"t_cpa": "soon"}, "t_cpa", "a number"),
        ({"t_cpa": True}, "t_cpa", "a number"),
        ({"wind": [1, 2]}, "wind", "three numbers"),
        ({"r_sphere": 5.0}, "r_sphere", "obstacle_radius"),
        ({"turn_probability": 1.5}, "turn_probability", "probab"),
        ({"a_max": math.nan}, "a_max", "finite"),
        ({"proposal": {"speed": {"distribution": "normal"}}}, "proposal.speed", "unknown"),
        ({"proposal": {"hmd": 3.0}}, "proposal.hmd", "table of a distribution"),
        ({"proposal": {}}, "proposal", "at least one"),
        (
            {"proposal": {"hmd": {"distribution": "normal", "loc": 0, "scale": 0}}},
            "proposal.hmd.scale",
            "table [proposal.hmd]",
        ),
        (
            {
                "t_cpa": 30.0,
                "proposal": {"t_cpa": {"distribution": "uniform", "low": 1, "high": 9}},
            },
            "proposal.t_cpa",
            "fixed",
        ),
    ],
)
def test_a_bad_key_is_refused_naming_it_the_table_and_the_file(tmp_path, data, parameter, said):
    path = _write(tmp_path, data, "bad_model.toml")
    with pytest.raises(InvalidParameterError) as err:
        read_model(path)
    assert err.value.parameter == parameter
    assert said in str(err.value)
    assert "bad_model.toml" in str(err.value)


def test_a_missing_or_broken_file_is_refused_naming_the_path(tmp_path):
    with pytest.raises(InvalidParameterError, match="cannot be read") as err:
        read_model(tmp_path / "none.toml")
    assert err.value.parameter == "path"
    broken = tmp_path / "broken.toml"
    broken.write_text("[hmd\n", encoding="utf-8")
    with pytest.raises(InvalidParameterError, match="not valid TOML"):
        read_model(broken)
