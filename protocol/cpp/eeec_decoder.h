// eeec streaming frame decoder. Included by the generated eeec_protocol.h
// after FrameError and the message table are declared: include that header.
//
// Frame on the wire:  COBS( header | payload | crc16_le ) 0x00
//   header = schema_hash16 (u16 le) | sender (u8) | seq (u8) | msg_id (u8) | payload_len (u8)
//   crc16  = CRC-16/CCITT-FALSE over header + payload
//
// The decoder un-stuffs COBS byte by byte into one buffer of MAX_FRAME bytes
// (no second buffer: ~130 bytes of RAM in all, counters included), never reads past it, and
// classifies every non-empty delimited chunk exactly once: frames_ok or one
// of the error counters. Empty chunks (0x00 0x00) are ignored, so a sender may
// emit a lone 0x00 to flush a receiver's partial frame.
#ifndef EEEC_DECODER_H
#define EEEC_DECODER_H

#include "eeec_framing.h"

namespace eeec {
namespace proto {

struct DecoderCounters {
    uint32_t frames_ok;
    uint32_t crc_errors;
    uint32_t cobs_errors;
    uint32_t length_errors;
    uint32_t oversize;
    uint32_t schema_mismatches;
    uint32_t unknown_ids;
    uint32_t invalid_fields;
    uint32_t seq_gaps;   // times a sender's seq did not follow its previous one
    uint32_t seq_lost;   // frames missing according to those gaps
    uint32_t resyncs;    // good frames that followed rejected bytes
    uint32_t rejected() const {
        return crc_errors + cobs_errors + length_errors + oversize + schema_mismatches + unknown_ids +
               invalid_fields;
    }
};

// Schema provides: HEADER_SIZE, MAX_PAYLOAD, HASH16 and
// static FrameError check(uint8_t id, const uint8_t* payload, uint8_t len).
template <class Schema>
class BasicFrameDecoder {
public:
    enum : uint16_t { MAX_FRAME = Schema::HEADER_SIZE + Schema::MAX_PAYLOAD + 2u };
    enum : uint8_t { SEQ_TRACKED_SENDERS = 4 };  // roles 0..3 (unknown, thalamus, motor, host)

    BasicFrameDecoder() { reset_counters(); reset(); }

    // Feed one received byte. Returns true when a valid frame has just been
    // completed; its accessors stay valid until the next feed().
    bool feed(uint8_t b) {
        if (b != 0) {
            if (hunting_) return false;
            if (remaining_ == 0) {  // a COBS code byte starts a block
                if (started_ && code_ != 0xFFu && !push(0)) return false;
                code_ = b;
                remaining_ = static_cast<uint8_t>(b - 1u);
                started_ = true;
            } else {
                --remaining_;
                push(b);
            }
            return false;
        }
        // Delimiter.
        bool ok = false;
        if (hunting_) {
            // oversize was already counted when the frame outgrew the buffer
        } else if (!started_) {
            reset();
            return false;  // empty chunk: ignored, not an error
        } else if (remaining_ != 0) {
            reject(FrameError::cobs);
        } else {
            ok = classify();
        }
        reset();
        return ok;
    }

    uint16_t schema_hash16() const { return get_u16(buf_); }
    uint8_t sender() const { return buf_[2]; }
    uint8_t seq() const { return buf_[3]; }
    uint8_t msg_id() const { return buf_[4]; }
    uint8_t payload_len() const { return buf_[5]; }
    const uint8_t* payload() const { return buf_ + Schema::HEADER_SIZE; }

    // Unpack the ready frame into a message struct if it is of that type.
    template <class M>
    bool get(M& m) const {
        return msg_id() == M::ID && unpack(payload(), payload_len(), m);
    }

    const DecoderCounters& counters() const { return counters_; }
    FrameError last_error() const { return last_error_; }
    // Set on every schema mismatch: the peer's hash16 and sender, for a clear report.
    uint16_t last_foreign_schema() const { return foreign_schema_; }
    uint8_t last_foreign_sender() const { return foreign_sender_; }

    void reset_counters() {
        DecoderCounters zero = DecoderCounters();
        counters_ = zero;
        last_error_ = FrameError::none;
        foreign_schema_ = 0;
        foreign_sender_ = 0;
        seq_seen_ = 0;
        dirty_ = false;
        for (uint8_t i = 0; i < SEQ_TRACKED_SENDERS; ++i) last_seq_[i] = 0;
    }

    // Drop a partial frame (e.g. after reopening the port).
    void reset() {
        len_ = 0;
        code_ = 0;
        remaining_ = 0;
        started_ = false;
        hunting_ = false;
    }

private:
    bool push(uint8_t b) {
        if (len_ >= MAX_FRAME) {
            hunting_ = true;  // discard up to the next delimiter
            reject(FrameError::oversize);
            return false;
        }
        buf_[len_++] = b;
        return true;
    }

    void reject(FrameError e) {
        last_error_ = e;
        dirty_ = true;
        switch (e) {
            case FrameError::cobs: ++counters_.cobs_errors; break;
            case FrameError::length: ++counters_.length_errors; break;
            case FrameError::crc: ++counters_.crc_errors; break;
            case FrameError::schema_mismatch: ++counters_.schema_mismatches; break;
            case FrameError::unknown_id: ++counters_.unknown_ids; break;
            case FrameError::invalid_field: ++counters_.invalid_fields; break;
            case FrameError::oversize: ++counters_.oversize; break;
            default: break;
        }
    }

    bool classify() {
        if (len_ < Schema::HEADER_SIZE + 2u) { reject(FrameError::length); return false; }
        const uint8_t body = static_cast<uint8_t>(len_ - 2u);
        if (crc16(buf_, body) != get_u16(buf_ + body)) { reject(FrameError::crc); return false; }
        if (schema_hash16() != Schema::HASH16) {
            foreign_schema_ = schema_hash16();
            foreign_sender_ = sender();
            reject(FrameError::schema_mismatch);
            return false;
        }
        if (payload_len() != body - Schema::HEADER_SIZE) { reject(FrameError::length); return false; }
        FrameError e = Schema::check(msg_id(), payload(), payload_len());
        if (e != FrameError::none) { reject(e); return false; }

        ++counters_.frames_ok;
        last_error_ = FrameError::none;
        if (dirty_) { ++counters_.resyncs; dirty_ = false; }
        track_seq();
        return true;
    }

    void track_seq() {
        const uint8_t s = sender();
        if (s >= SEQ_TRACKED_SENDERS) return;
        const uint8_t bit = static_cast<uint8_t>(1u << s);
        if (seq_seen_ & bit) {
            const uint8_t missing = static_cast<uint8_t>(seq() - last_seq_[s] - 1);
            if (missing != 0) { ++counters_.seq_gaps; counters_.seq_lost += missing; }
        }
        seq_seen_ |= bit;
        last_seq_[s] = seq();
    }

    uint8_t buf_[MAX_FRAME];
    uint8_t len_;
    uint8_t code_;
    uint8_t remaining_;
    bool started_;
    bool hunting_;
    bool dirty_;
    FrameError last_error_;
    uint16_t foreign_schema_;
    uint8_t foreign_sender_;
    uint8_t seq_seen_;
    uint8_t last_seq_[SEQ_TRACKED_SENDERS];
    DecoderCounters counters_;
};

}  // namespace proto
}  // namespace eeec

#endif  // EEEC_DECODER_H
