"""A registry scored against reference objects (benchmarks/reference_scoring.py), and the
registry's evidence rules taken from a detector's model (services/lifter/evidence.py)."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from benchmarks.reference_scoring import read_reference, score
from liftnav.messages import EvidenceRules
from services.lifter.evidence import registry_params_for
from services.lifter.registry import RegistryParams


def _instance(id_, label, centroid):
    return SimpleNamespace(id=id_, label=label, centroid_world_m=np.asarray(centroid, float))


def test_references_are_turned_into_liftnav_frame_and_matched_one_to_one_within_their_radius(tmp_path):
    path = tmp_path / "reference.json"
    path.write_text(json.dumps({"match_radius_m": 0.5, "objects": [
        {"label": "chair", "centroid_m": [1.0, 0.0, 0.0]},
        {"label": "chair", "centroid_m": [3.0, 0.0, 0.0]},
        {"label": "dining table", "centroid_m": [0.0, 2.0, 0.0], "match_radius_m": 1.0},
    ]}))  # fmt: skip
    y_up_to_z_up = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
    references = read_reference(path, y_up_to_z_up)
    np.testing.assert_allclose(references[2].centroid_m, [0.0, 0.0, 2.0])
    instances = [
        _instance(1, "chair", [1.1, 0, 0]),  # the first chair, 0.1 m off
        _instance(2, "chair", [1.2, 0, 0]),  # a second lift of the same chair: false
        _instance(3, "dining table", [0.0, 0.0, 2.8]),  # within the table's own 1 m
        _instance(4, "book", [5, 5, 5]),  # a class the reference does not list
    ]
    result = score(instances, references)
    chair = result["classes"]["chair"]
    assert (chair["matched"], chair["precision"], chair["recall"]) == (1, 0.5, 0.5)
    assert chair["centroid_errors_m"] == [0.1]
    assert result["classes"]["dining table"]["recall"] == 1.0
    assert result["unreferenced"] == {"book": 1}
    assert result["totals"] == {"precision": 0.667, "recall": 0.667, "median_centroid_error_m": 0.45}


def test_a_reference_that_is_not_one_says_what_it_should_be(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"objects": [{"label": "tv", "centroid_m": [1, 2]}]}))
    with pytest.raises(ValueError, match="centroid_m must be three finite numbers"):
        read_reference(path, np.eye(4))


def test_a_models_evidence_rules_replace_the_lifters_own_but_for_what_the_operator_set():
    own = RegistryParams(min_support=0.4, min_looks=4, min_views=2)
    rules = EvidenceRules(min_support=0.22, min_looks=5, min_views=1)
    assert registry_params_for(own, rules, set()) == RegistryParams(min_support=0.22, min_looks=5, min_views=1)
    kept = registry_params_for(own, rules, {"min_support"})  # LIFTER_REGISTRY__MIN_SUPPORT was set
    assert (kept.min_support, kept.min_looks, kept.min_views) == (0.4, 5, 1)
    assert registry_params_for(own, None, set()) == own
