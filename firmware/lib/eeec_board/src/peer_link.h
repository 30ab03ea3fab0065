// The link between the two boards: UART1 (Serial1), crossed over, grounds joined.
//
// The thalamus sends every SonarReadings here too, the motor board every
// MotorStatus; each decodes the other's frames with the generated decoder (a
// decoder of its own: its seq numbers and counters are the peer's, not the
// host's) and obeys exactly one message from exactly one role here:
// SonarReadings from the thalamus on the motor board, MotorStatus from the
// motor board on the thalamus. Anything else that decodes (a host plugged
// into the wrong port, the board's own frames looped back) is counted as
// refused and dropped. The host cannot reach this port.
//
// Bounded work: next_frame() reads at most `max_bytes` per loop pass and
// returns at most one frame, so a babbling peer cannot hold the loop.
// Sending never waits: a frame that does not fit the TX buffer is dropped
// and counted (the peer judges freshness by age, not by every frame).
#ifndef EEEC_PEER_LINK_H
#define EEEC_PEER_LINK_H

#include <stdint.h>

#include <Arduino.h>

#include "eeec_protocol.h"

namespace eeec {

class PeerLink {
public:
    PeerLink(HardwareSerial& port, proto::BoardRole self, proto::BoardRole peer, uint8_t accepted_id);

    void begin(uint32_t baud);
    // True when the accepted message from the peer role is ready in frame();
    // reads at most `max_bytes` bytes of the UART first.
    bool next_frame(uint16_t max_bytes);
    const proto::FrameDecoder& frame() const { return dec_; }

    template <class M>
    bool send(const M& m) {
        if (!tx_room()) {  // checked before encoding: a full ring costs nothing
            ++tx_dropped_;
            return false;
        }
        const size_t n = proto::encode(m, seq_, tx_, sizeof tx_, static_cast<uint8_t>(self_));
        return n && write(tx_, n);
    }

    uint32_t accepted() const { return accepted_; }
    uint32_t refused() const { return refused_; }
    uint32_t tx_dropped() const { return tx_dropped_; }
    uint32_t rx_overruns() const { return rx_overruns_; }
    const proto::DecoderCounters& counters() const { return dec_.counters(); }

private:
    bool tx_room() const { return port_.availableForWrite() >= static_cast<int>(proto::MAX_ENCODED); }
    bool write(const uint8_t* buf, size_t n);

    HardwareSerial& port_;
    proto::BoardRole self_;
    proto::BoardRole peer_;
    uint8_t accepted_id_;
    proto::FrameDecoder dec_;
    uint8_t tx_[proto::MAX_ENCODED];
    uint8_t seq_;
    uint32_t accepted_;
    uint32_t refused_;
    uint32_t tx_dropped_;
    uint32_t rx_overruns_;
};

}  // namespace eeec

#endif
