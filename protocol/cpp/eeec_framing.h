// eeec serial framing primitives: CRC-16/CCITT-FALSE, COBS, little-endian field access.
//
// Hand-written, self-contained, plain C++11: no STL, no exceptions, no heap,
// so the same code runs on the ATmega2560 (avr-gcc 5.4) and natively (g++/clang++).
// The generated eeec_protocol.h includes this file; include that one instead.
#ifndef EEEC_FRAMING_H
#define EEEC_FRAMING_H

#include <stddef.h>
#include <stdint.h>

namespace eeec {
namespace proto {

// ---- CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, not reflected, xorout 0.
// Check value: crc16("123456789") == 0x29B1. Table-free (no RAM cost on AVR).
inline uint16_t crc16_update(uint16_t crc, uint8_t b) {
    crc = static_cast<uint16_t>((crc >> 8) | (crc << 8));
    crc ^= b;
    crc ^= static_cast<uint16_t>((crc & 0xFFu) >> 4);
    crc ^= static_cast<uint16_t>(crc << 12);
    crc ^= static_cast<uint16_t>((crc & 0xFFu) << 5);
    return crc;
}

inline uint16_t crc16(const uint8_t* data, size_t len, uint16_t crc = 0xFFFFu) {
    for (size_t i = 0; i < len; ++i) crc = crc16_update(crc, data[i]);
    return crc;
}

// ---- Little-endian access. Explicit shifts, never memcpy of structs, so the
// wire format does not depend on the compiler's layout or the CPU's byte order.
inline void put_u8(uint8_t* p, uint8_t v) { p[0] = v; }
inline void put_u16(uint8_t* p, uint16_t v) {
    p[0] = static_cast<uint8_t>(v);
    p[1] = static_cast<uint8_t>(v >> 8);
}
inline void put_u32(uint8_t* p, uint32_t v) {
    p[0] = static_cast<uint8_t>(v);
    p[1] = static_cast<uint8_t>(v >> 8);
    p[2] = static_cast<uint8_t>(v >> 16);
    p[3] = static_cast<uint8_t>(v >> 24);
}
inline void put_i8(uint8_t* p, int8_t v) { p[0] = static_cast<uint8_t>(v); }
inline void put_i16(uint8_t* p, int16_t v) { put_u16(p, static_cast<uint16_t>(v)); }
inline void put_i32(uint8_t* p, int32_t v) { put_u32(p, static_cast<uint32_t>(v)); }

inline uint8_t get_u8(const uint8_t* p) { return p[0]; }
inline uint16_t get_u16(const uint8_t* p) {
    return static_cast<uint16_t>(p[0] | (static_cast<uint16_t>(p[1]) << 8));
}
inline uint32_t get_u32(const uint8_t* p) {
    return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
           (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
// Two's complement without relying on implementation-defined narrowing.
inline int8_t get_i8(const uint8_t* p) {
    return p[0] < 0x80u ? static_cast<int8_t>(p[0]) : static_cast<int8_t>(static_cast<int16_t>(p[0]) - 256);
}
inline int16_t get_i16(const uint8_t* p) {
    uint16_t u = get_u16(p);
    return u < 0x8000u ? static_cast<int16_t>(u) : static_cast<int16_t>(-static_cast<int16_t>(static_cast<uint16_t>(~u)) - 1);
}
inline int32_t get_i32(const uint8_t* p) {
    uint32_t u = get_u32(p);
    return u < 0x80000000UL ? static_cast<int32_t>(u) : -static_cast<int32_t>(~u) - 1;
}

// ---- COBS (Consistent Overhead Byte Stuffing). The encoded bytes contain no
// 0x00, so 0x00 can delimit frames and a receiver resynchronises at the next one.
inline size_t cobs_max_encoded(size_t n) { return n + n / 254u + 1u; }

// Streaming encoder: push() raw bytes, finish() closes the last block.
// On overflow it stops writing and ok() turns false.
class CobsWriter {
public:
    CobsWriter(uint8_t* out, size_t cap) : out_(out), cap_(cap), pos_(1), code_pos_(0), code_(1), ok_(cap > 0) {}
    void push(uint8_t b) {
        if (!ok_) return;
        if (b == 0) {
            close_block();
        } else {
            if (pos_ >= cap_) { ok_ = false; return; }
            out_[pos_++] = b;
            if (++code_ == 0xFFu) close_block();
        }
    }
    // Returns the encoded length (no delimiter), 0 on overflow.
    size_t finish() {
        if (!ok_) return 0;
        out_[code_pos_] = code_;
        return pos_;
    }
    bool ok() const { return ok_; }

private:
    void close_block() {
        out_[code_pos_] = code_;
        if (pos_ >= cap_) { ok_ = false; return; }
        code_pos_ = pos_++;
        code_ = 1;
    }
    uint8_t* out_;
    size_t cap_, pos_, code_pos_;
    uint8_t code_;
    bool ok_;
};

// Whole-buffer helpers (tests, tools). Return the output length; 0 on overflow
// (and, for decode, on malformed input; an empty COBS frame is never valid).
inline size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out, size_t cap) {
    CobsWriter w(out, cap);
    for (size_t i = 0; i < n; ++i) w.push(in[i]);
    return w.finish();
}

// Decodes one frame without its delimiter. A 0x00 inside, or a block running
// past the end, is malformed. `*out_len` gets the decoded length.
inline bool cobs_decode(const uint8_t* in, size_t n, uint8_t* out, size_t cap, size_t* out_len) {
    size_t i = 0, o = 0;
    if (n == 0) return false;
    while (i < n) {
        uint8_t code = in[i++];
        if (code == 0) return false;
        for (uint8_t k = 1; k < code; ++k) {
            if (i >= n || in[i] == 0 || o >= cap) return false;
            out[o++] = in[i++];
        }
        if (code != 0xFFu && i < n) {
            if (o >= cap) return false;
            out[o++] = 0;
        }
    }
    *out_len = o;
    return true;
}

}  // namespace proto
}  // namespace eeec

#endif  // EEEC_FRAMING_H
