import crane_control.scenario as sc
from crane_control import CraneParameters, paper_scenario


def test_designs_are_cached_and_the_cache_is_bounded(monkeypatch):
    s = paper_scenario()
    assert s.designs() is s.designs()
    # with a nominal design crane, the simulated crane's friction does not reach the design
    plant = CraneParameters(f_c=1.0, f_s=1.2)
    assert s.replace(params=plant, design_params=CraneParameters()).designs() is s.designs()
    monkeypatch.setattr(sc, "_DESIGN_CACHE_SIZE", 2)
    for m_p in (0.45, 0.5, 0.55):
        paper_scenario(params=CraneParameters(m_p=m_p)).designs()
    assert len(sc._DESIGN_CACHE) <= 2


def test_describe_is_plain_data():
    d = paper_scenario().describe()
    assert d["horizon"] == 10.0 and d["rope"]["l_end"] == 0.2 and d["l_range"] == [0.1, 0.7]
