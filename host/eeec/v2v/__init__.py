"""V2V fear expression (paper step 6a): a vehicle tells its neighbours its fear level.

One datagram = one protocol frame (`FearBroadcast`, protocol/messages.toml), so it
carries the protocol's CRC-16, schema hash and sequence number; UDP multicast
(default 239.255.70.70:47070, TTL 1). docs/v2v.md has the format, the counters and
the security note (unauthenticated: advisory only).

    from eeec.v2v import FearMessage, encode, decode, Receiver, MulticastSender, MulticastListener

    data = encode(FearMessage(vehicle_id=7, seq=1, t_s=12.3, level=3, intensity=0.64,
                              speed_mps=1.5, braking=True))
    rx = Receiver(known={7, 8}, own_id=9)
    msg = rx.accept(data, now=12.31)      # FearMessage, or None (dropped and counted)
    rx.counters                            # accepted, malformed, unknown_sender, own, duplicate
"""
from .codec import FearMessage, V2VError, decode, encode
from .net import DEFAULT_GROUP, DEFAULT_PORT, MulticastListener, MulticastSender
from .receiver import Receiver

__all__ = ["FearMessage", "V2VError", "decode", "encode", "Receiver", "MulticastSender", "MulticastListener",
           "DEFAULT_GROUP", "DEFAULT_PORT"]
