import numpy as np

from services.lifter.lifting import Observation
from services.lifter.registry import ObjectRegistry, RegistryParams
from tests.unit.test_lifting import CLUSTERING_ONLY


def end_of_couch(x_m, box_x_m, frames, *, cut=True, label="couch", seed=0):
    """Observations of one end of a long couch seen from close by: points near x_m, each view's
    box the part in sight (box_x_m), the mask cut by the image's border."""
    rng = np.random.default_rng(seed)
    observations = []
    for frame in frames:
        point = np.array([x_m, 5.9, 0.5]) + rng.normal(scale=0.03, size=3)
        low, high = np.array([box_x_m[0], 5.6, 0.45]), np.array([box_x_m[1], 6.1, 0.67])
        observations.append(Observation(label, 0.8, point, low, high, frame, np.array([x_m, 5.6, 1.4]), cut))
    return observations


def lifted(observations):
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    registry.add(observations)
    registry.flush()
    return registry.instances()


def test_the_two_ends_of_a_couch_the_frame_cut_are_one_couch():
    # hall's 2 m couch, flown over: its far ends seen in turn, 1.2 m apart, boxes 0.2 m apart.
    instances = lifted(end_of_couch(5.6, (4.6, 6.0), range(0, 7)) + end_of_couch(4.1, (4.0, 4.4), range(20, 25)))
    assert len(instances) == 1
    np.testing.assert_allclose(instances[0].centroid_world_m[0], 5.0, atol=0.15)


def test_two_couches_seen_whole_stay_two():
    instances = lifted(
        end_of_couch(5.6, (4.6, 6.0), range(0, 7), cut=False) + end_of_couch(4.1, (4.0, 4.4), range(20, 25), cut=False)
    )
    assert len(instances) == 2


def test_two_cut_pieces_one_frame_shows_together_stay_two():
    # Two chairs at the image's edge, side by side: a frame that holds both says they are two.
    instances = lifted(end_of_couch(5.6, (4.6, 6.0), range(0, 7)) + end_of_couch(4.1, (4.0, 4.4), range(6, 11)))
    assert len(instances) == 2
