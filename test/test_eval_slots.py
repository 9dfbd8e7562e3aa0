"""rev eval records, per episode, the TPP slots and the anchors where the gripper changed."""
import numpy as np

from helpers.tiny_policy import observation, tiny_parts, tiny_policy
from rev_core import actions as A
from rev_core.baselines import WithheldPointPolicy
from rev_ros.evaluation.outcomes import EpisodeOutcome, outcome_records, slot_record


def test_slot_record_reads_the_slots_and_the_gripper_changes_of_the_history():
    parts = tiny_parts(6, 5)
    pol, demo = tiny_policy(parts)
    assert slot_record(pol) == ([], [])
    pol.set_referring_point([0.3, 0.0, 0.3])
    while not pol.done:
        pol.step(observation(pol, demo))
    slots, changes = slot_record(pol)
    grip = pol.history[:, A.GRIPPER]
    assert slots == [pol.k] and 0 < slots[0] < 6
    assert changes == [j for j in range(1, len(grip)) if grip[j] != grip[j - 1]]
    assert slot_record(WithheldPointPolicy(tiny_policy(parts)[0]))[0] == []
    assert slot_record(object()) == ([], [])
    out = EpisodeOutcome('lift', 'via', 'rev', 1, True, 0.0, np.zeros((2, 3)), 0.1, slots=slots,
                         gripper_changes=changes)
    rec = outcome_records([out])[0]
    assert rec['slots'] == slots and rec['gripper_changes'] == changes
