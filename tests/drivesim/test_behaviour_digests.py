"""LaneKeep and Follow return what they returned when the fixture was recorded, key by key.

The fixture (``fixtures/behaviour_digests.json``) was recorded before the sensor-rig refactor
with ``python -m tests.drivesim.behaviour --write``; re-record it only for an intended
behaviour change, and say so in the commit.
"""
import json

import numpy as np
import pytest

from tests.drivesim.behaviour import FIXTURE, TASKS, record, renderer_fingerprint

EXPECTED = json.loads(FIXTURE.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("task", sorted(TASKS))
def test_observations_rewards_and_infos_are_unchanged(task):
    want = EXPECTED["tasks"][task]
    got = record(task)
    same_renderer = renderer_fingerprint() == EXPECTED["renderer"]
    assert sorted(got["digests"]) == sorted(want["digests"]), "the set of obs / info keys changed"
    if same_renderer:  # the machine the fixture was recorded on: bit for bit
        changed = [k for k, d in want["digests"].items() if got["digests"][k] != d]
        assert not changed, f"{task}: these keys differ from the recorded run: {changed}"
    assert sorted(got["block_means"]) == sorted(want["block_means"])
    for k, recorded in want["block_means"].items():  # elsewhere values may round differently, never more
        np.testing.assert_allclose(got["block_means"][k], recorded, rtol=1e-3, atol=1e-6, err_msg=k)
