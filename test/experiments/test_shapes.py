"""Pushes of the validation shapes, with the action sets or with actions drawn over a range."""

from __future__ import annotations

from pioneer_push_predictor.config import shipped_model_path
from pioneer_push_predictor.experiments import shape_pushes, validation_objects
from pioneer_push_predictor.experiments.pushes import ACTION_SETS
from pioneer_push_predictor.learning import ACTION_RANGES, load_model


def test_drawn_actions_lie_in_each_links_range_and_are_not_trained_ones():
    model = load_model(shipped_model_path())
    shape = validation_objects()[0]
    (drawn,) = shape_pushes(model, [shape], contacts_per_link=1, seed=4, actions_per_contact=2)
    (paper,) = shape_pushes(model, [shape], contacts_per_link=1, seed=4)
    assert drawn.name == paper.name
    links = {p.link for p in drawn.pushes}
    assert links and len(drawn.pushes) == 2 * len(links)
    for push in drawn.pushes:
        assert ACTION_RANGES[push.link].contains(push.action)
        assert not any(push.action.matches(a) for a in ACTION_SETS[push.link])
    # Without drawn actions every contact is pushed with its link's action set once.
    assert len(paper.pushes) == sum(len(ACTION_SETS[link]) for link in links)
