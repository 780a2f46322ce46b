"""The tiny query-density training set the training, evaluation and bag tests share."""

from dataclasses import replace

from pioneer_push_predictor.experiments import ACTION_TRAINING_PLAN, TRAINING_PLAN

#: 4 contacts per link, 1 repeat: 12 front + 8 side pushes of the training cube.
TINY_PLAN = replace(TRAINING_PLAN, contacts_per_link=4, repeats=1)
#: The seed the session's tiny set is made with.
TINY_SEED = 3

#: The tiny set over the action range: 3 contacts per link, 3 drawn actions each (18 pushes).
TINY_ACTION_PLAN = replace(ACTION_TRAINING_PLAN, contacts_per_link=3, actions_per_contact=3)
