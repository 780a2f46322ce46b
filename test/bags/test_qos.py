"""QoS adaptation follows ros2 bag: the weakest offered reliability and durability."""

from __future__ import annotations

import pytest
from rosbags.interfaces import QosDurability, QosReliability, QosTime

from pioneer_push_predictor.bags import (
    DEFAULT_QOS,
    INFINITE_NS,
    QUEUE_DEPTH,
    adapted_qos,
    time_from_ns,
    time_to_ns,
)

RELIABLE_LATCHED = DEFAULT_QOS._replace(durability=QosDurability.TRANSIENT_LOCAL, depth=1)
BEST_EFFORT = DEFAULT_QOS._replace(reliability=QosReliability.BEST_EFFORT, depth=5)


def test_no_offers_gives_reliable_volatile():
    q = adapted_qos([])
    assert q.reliability == QosReliability.RELIABLE
    assert q.durability == QosDurability.VOLATILE
    assert q.depth == QUEUE_DEPTH


def test_all_latched_stays_latched():
    q = adapted_qos([RELIABLE_LATCHED, RELIABLE_LATCHED])
    assert q.durability == QosDurability.TRANSIENT_LOCAL
    assert q.reliability == QosReliability.RELIABLE


def test_one_best_effort_publisher_makes_it_best_effort_volatile():
    q = adapted_qos([RELIABLE_LATCHED, BEST_EFFORT], depth=7)
    assert q.reliability == QosReliability.BEST_EFFORT
    assert q.durability == QosDurability.VOLATILE
    assert q.depth == 7


@pytest.mark.parametrize("ns", [0, 1, 999_999_999, 1_000_000_000, 12_345_678_901, INFINITE_NS])
def test_time_round_trip(ns):
    assert time_to_ns(time_from_ns(ns)) == ns


def test_legacy_infinity_is_infinity():
    assert time_to_ns(QosTime(2**31 - 1, 2**32 - 1)) == INFINITE_NS
