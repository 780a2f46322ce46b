"""Score models' action-conditioned motion models, each at its own action bandwidths, on
pushes of a validation set over the action range (improved RO+3OE, tuning budget, mean
``d_norm`` with L = 0.4 m): e.g. the default and the tuned bandwidths on a validation set
the tuning did not see.

    python scripts/score_action_models.py VAL.npz PUSHES OUT.json MODEL.npz [MODEL.npz ...]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from pioneer_push_predictor.experiments import RunOptions, load_push_set
from pioneer_push_predictor.training.actions import score_action_models


def main(argv: list[str]) -> None:
    validation, pushes, out, *models = argv
    options = RunOptions(workers=2, progress=True)
    scores = score_action_models(models, load_push_set(validation), int(pushes), options=options)
    for s in scores:
        print(
            f"{s['model']}: d_norm {s['d_norm_mean']:.4f} best {s['best_d_norm_mean']:.4f} over "
            f"{s['pushes']} pushes ({s['failed']} failed) at {s['bandwidths']}"
        )
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(scores, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1:])
