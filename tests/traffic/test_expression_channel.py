"""The simulated V2V channel: latency, loss, staleness, and the receivers' drop counters."""
import math

import numpy as np
import pytest

from sim_bench.traffic.expression import ChannelError, ChannelParams, V2VMedium


def _medium(**kw):
    m = V2VMedium(ChannelParams(enabled=True, **kw), 0.1, np.random.default_rng(1))
    for v in ("a", "b"):
        m.join(v)
    return m


def test_a_datagram_arrives_after_the_latency_and_goes_stale():
    m = _medium(latency_s=0.3, loss=0.0, max_age_s=0.5)
    m.send(0.0, "a", 3, 0.7, 10.0, True)
    for k in range(3):
        m.deliver(0.1 * (k + 1), {"a": "b"})
        if k < 2:
            assert math.isnan(m.ahead_fear(0.1 * (k + 1), "b", "a"))    # still on the air
    assert m.ahead_fear(0.3, "b", "a") == pytest.approx(0.7)
    assert math.isnan(m.ahead_fear(0.3, "b", None))                   # no leader: nothing
    assert math.isnan(m.ahead_fear(0.9, "b", "a"))                    # older than max_age_s
    assert m.counters()["stale_unused"] == 1


def test_loss_corruption_and_rogues_are_counted():
    m = _medium(latency_s=0.0, loss=0.3, corrupt_prob=0.3, rogue_per_s=5.0)
    for k in range(2000):
        m.send(0.1 * k, "a", 1, 0.2, 5.0, False)
        m.deliver(0.1 * k, {"a": "b"})
    c = m.counters()
    assert c["sent"] == 2000
    assert 500 < c["lost"] < 700
    assert c["delivered"] == c["sent"] - c["lost"]
    assert c["rx_malformed"] == c["corrupted"] > 300
    assert c["rx_unknown_sender"] == c["rogue_sent"] > 1500
    assert c["rx_accepted"] == c["delivered"] - c["corrupted"]


@pytest.mark.parametrize("data, needle", [({"loss": 1.5}, "v2v.loss = 1.5"), ({"colour": 1}, "v2v.colour"),
                                          ({"enabled": "yes"}, "v2v.enabled")])
def test_bad_channel_parameters_are_named(data, needle):
    with pytest.raises(ChannelError, match=None) as ei:
        ChannelParams.from_dict(data)
    assert needle in str(ei.value)
