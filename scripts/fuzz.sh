#!/usr/bin/env bash
# A longer fuzzing campaign with the test suite's generators (PointCloud2 messages through the
# decoders, pointcloud_node and predictor_node; PredictPush requests through validation and
# the service callback). The test suite runs 1,000 examples per generator; this runs N.
#
#   scripts/fuzz.sh [N]        # default N = 20000; prints pytest's summary and the time taken
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-20000}"
start=$(date +%s)
FUZZ_EXAMPLES="$N" nice -n 10 .venv/bin/python -m pytest -q -p no:cacheprovider \
    test/ros/test_fuzz_pointcloud2.py test/ros/test_fuzz_predict_push.py -k "not degenerate"
echo "fuzz: $N examples per generator in $(( $(date +%s) - start )) s"
