import inspect

import pytest

import crane_control.methods as methods
from crane_control import CraneParameters, design_hinf, design_mrac, paper_scenario


def test_designs_are_cached_and_the_cache_is_bounded(monkeypatch):
    s = paper_scenario()
    assert s.designs() is s.designs()
    # with a nominal design crane, the simulated crane's friction does not reach the design
    plant = CraneParameters(f_c=1.0, f_s=1.2)
    assert s.replace(crane=plant, design_crane=CraneParameters()).designs() is s.designs()
    monkeypatch.setattr(methods, "_CACHE_SIZE", 2)
    for m_p in (0.45, 0.5, 0.55):
        paper_scenario(crane=CraneParameters(m_p=m_p)).designs()
    assert len(methods._CACHE) <= 2


def test_describe_is_plain_data():
    d = paper_scenario().describe()
    assert d["horizon"] == 10.0 and d["rope"]["l_end"] == 0.2 and d["l_range"] == [0.1, 0.7]


@pytest.mark.parametrize("field,valid",
                         [("hinf_options", methods.HINF_OPTIONS), ("mrac_options", methods.MRAC_OPTIONS)])
def test_unknown_design_options_are_refused_at_construction(field, valid):
    with pytest.raises(ValueError, match=rf"Scenario.{field} has unknown option\(s\) \['foo'\]; valid") as info:
        paper_scenario(**{field: {"foo": 1}})
    assert str(list(valid)) in str(info.value)
    # the scenario sets these itself, so they are not options
    with pytest.raises(ValueError, match="unknown option"):
        paper_scenario(**{field: {"crane": CraneParameters()}})


def test_option_names_are_the_design_functions_keywords():
    hinf_kw = set(inspect.signature(design_hinf).parameters) - {"crane", "l_range", "polytope"}
    mrac_kw = set(inspect.signature(design_mrac).parameters) - {"hinf", "crane"}
    assert set(methods.HINF_OPTIONS) == hinf_kw and {"Cz", "Dz", "limits", "solver"} <= hinf_kw
    assert set(methods.MRAC_OPTIONS) == mrac_kw and {"Gamma", "sigma", "f_cv"} <= mrac_kw
    paper_scenario(hinf_options={"margin": 1e-6}, mrac_options={"sigma": 0.1})  # valid names pass


def test_bad_adaptive_law_names_the_valid_ones():
    with pytest.raises(ValueError, match=r"adaptive_law = 'sigma-mod'; valid: \['sigma', 'emod', 'projection'\]"):
        paper_scenario(adaptive_law="sigma-mod")


def test_a_transfer_is_a_scenario_reference():
    import json

    from crane_control import PositionReference, ShapedReference, TransferReference, zvd_reference

    paper = paper_scenario()
    # the paper keeps eq. (29) exactly, and its description is the fields it always had
    assert paper.position_reference == PositionReference(0.6, 8.33)
    assert paper.describe()["position_reference"] == {"r_final": 0.6, "rate": 8.33}
    ref = TransferReference(0.5, 1.5, 0.2)
    s = paper.replace(position_reference=ref)
    assert s.r_final == 0.5
    d = s.describe()["position_reference"]
    assert d == {"kind": "TransferReference", "distance": 0.5, "duration": 1.5, "t_start": 0.2}
    json.dumps(s.describe())  # plain data
    assert s.designs() is paper.designs()  # the reference is no part of a design
    for bad in (zvd_reference(ref), ShapedReference(ref, (1.0,), (0.0,)), 0.6, None):
        with pytest.raises(TypeError, match="Scenario.position_reference must be a PositionReference or "
                                            "TransferReference"):
            paper.replace(position_reference=bad)


def test_a_campaign_sample_keeps_the_kind_of_reference():
    """The sampled target replaces a transfer's distance (its timing kept), as it replaces eq. (29)'s r_final."""
    from crane_control import TransferReference, campaign

    row = campaign.latin_hypercube(3, seed=1).iloc[1]
    base = paper_scenario(position_reference=TransferReference(0.6, 1.7, 0.1))
    sample = campaign.sample_scenario(base, row)
    assert sample.position_reference == TransferReference(float(row["r_final"]), 1.7, 0.1)
    assert campaign.sample_scenario(paper_scenario(), row).position_reference.rate == 8.33
