"""CraneResponse: the keywords shared by the simulators (signal_labels, set_provenance)."""

import numpy as np
import pytest

from crane_control.plant import jib_crane
from crane_control.response import CraneResponse, signal_labels


def test_signal_labels_are_the_systems_names_as_lists():
    crane = jib_crane(friction="smooth")
    labels = signal_labels(crane)
    assert labels == {"output_labels": list(crane.output_labels), "state_labels": list(crane.state_labels),
                      "input_labels": list(crane.input_labels)}
    assert all(type(v) is list for v in labels.values())
    T = np.linspace(0.0, 1.0, 3)
    resp = CraneResponse(T, np.zeros((crane.noutputs, 3)), np.zeros((crane.nstates, 3)),
                         np.zeros((crane.ninputs, 3)), **labels)
    assert resp.output_labels == list(crane.output_labels) and resp.input_labels == ["I_t", "I_h"]


def test_set_provenance_replaces_all_six_and_none_is_optional():
    resp = CraneResponse([0.0, 1.0], np.zeros((1, 2)), output_labels=["l"], engine="fast", scenario="s",
                         method="proposed", friction="exact", hinf="K", mrac="law")
    assert (resp.engine, resp.scenario, resp.method, resp.friction, resp.hinf, resp.mrac) == \
        ("fast", "s", "proposed", "exact", "K", "law")
    resp.set_provenance(engine="blocks", scenario=None, method="conventional", friction="karnopp", hinf=None,
                        mrac=None)
    assert (resp.engine, resp.scenario, resp.method, resp.friction, resp.hinf, resp.mrac) == \
        ("blocks", None, "conventional", "karnopp", None, None)
    with pytest.raises(TypeError):
        resp.set_provenance(engine="fast")  # all six are required: none is left from an earlier run
