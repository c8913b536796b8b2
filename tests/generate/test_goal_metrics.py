"""evaluate_goals on a furnished stage with a small untrained model: its plumbing, not the
shipped checkpoint's quality (the card's goal tables are that)."""

from __future__ import annotations


from pets_usd.core.species.template import default_cat
from pets_usd.generate.goal_metrics import evaluate_goals
from tests.generate.helpers import small_model
from tests.generate.test_goals import furnished_stage


def test_each_goal_is_scored_and_the_seam_switch_reaches_the_sampler(tmp_path):
    model = small_model()
    room = furnished_stage(tmp_path / "room.usda")
    cat = default_cat()
    summary, eased = evaluate_goals(room, cat, model, goals=3, seed=0)
    assert summary["goals"] == 3 and len(eased) == 3
    assert {o.behavior for o in eased} <= {"walk", "sit", "lie", "jump_up"}
    # the motion issue's contact figures over the directed motions (shares of paw-frames and frames)
    contact = summary["contact"]
    assert set(contact) == {"stance_within_3cm", "paw_inside_frames", "penetration_cm", "paw_floating_cm"}
    assert 0.0 <= contact["stance_within_3cm"] <= 1.0 and 0.0 <= contact["paw_inside_frames"] <= 1.0
    _, again = evaluate_goals(room, cat, model, goals=3, seed=0)
    _, own = evaluate_goals(room, cat, model, goals=3, seed=0, seam_easing=False)
    assert [o.distance for o in again] == [o.distance for o in eased]
    # the same goals, starts and draws; only the chained clips' first steps differ
    assert [o.behavior for o in own] == [o.behavior for o in eased]
    assert any(abs(a.distance - b.distance) > 1e-6 for a, b in zip(own, eased))
