// libFuzzer target: the streaming FrameDecoder against a whole-chunk oracle.
//
// For any input, every non-empty chunk between delimiters must be classified
// exactly once (counters add up), a frame the decoder accepts must also be
// accepted by the oracle built from cobs_decode + crc16 + check_payload, and
// re-encoding an accepted frame must reproduce the original chunk. ASan/UBSan
// catch any out-of-bounds access or undefined arithmetic on the way.
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "eeec_protocol.h"

using namespace eeec::proto;

namespace {

// Oracle: classify one chunk (without delimiter) the way the README says.
FrameError oracle(const uint8_t* chunk, size_t n) {
    if (n > MAX_ENCODED - 2u) return FrameError::oversize;
    uint8_t raw[256];
    size_t len = 0;
    if (!cobs_decode(chunk, n, raw, sizeof raw, &len)) return FrameError::cobs;
    if (len > MAX_FRAME) return FrameError::oversize;
    if (len < HEADER_SIZE + 2u) return FrameError::length;
    if (crc16(raw, len - 2) != get_u16(raw + len - 2)) return FrameError::crc;
    if (get_u16(raw) != SCHEMA_HASH16) return FrameError::schema_mismatch;
    if (raw[5] != len - 2 - HEADER_SIZE) return FrameError::length;
    return check_payload(raw[4], raw + HEADER_SIZE, raw[5]);
}

void check(bool ok) {
    if (!ok) abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    FrameDecoder dec;
    size_t chunk_start = 0;
    uint32_t chunks = 0;
    uint32_t oracle_ok = 0;
    for (size_t i = 0; i < size; ++i) {
        bool ready = dec.feed(data[i]);
        if (data[i] != 0) {
            check(!ready);
            continue;
        }
        const size_t n = i - chunk_start;
        if (n > 0) {
            ++chunks;
            FrameError want = oracle(data + chunk_start, n);
            check(ready == (want == FrameError::none));
            if (ready) {
                ++oracle_ok;
                uint8_t out[MAX_ENCODED];
                size_t m = encode_frame(dec.msg_id(), dec.payload(), dec.payload_len(), dec.sender(), dec.seq(), out,
                                        sizeof out);
                // re-encoding gives the chunk back, between its two delimiters
                check(m == n + 2 && out[0] == 0 && memcmp(out + 1, data + chunk_start, n) == 0 && out[n + 1] == 0);
            } else if (want != FrameError::oversize) {
                check(dec.last_error() == want);
            }
        } else {
            check(!ready);
        }
        chunk_start = i + 1;
    }
    const DecoderCounters& c = dec.counters();
    check(c.frames_ok == oracle_ok);
    // A trailing unterminated chunk may already have counted oversize.
    const bool tail_oversize = size - chunk_start > MAX_ENCODED - 2u;
    check(c.frames_ok + c.rejected() == chunks + (tail_oversize ? 1u : 0u));
    check(c.resyncs <= c.frames_ok);
    return 0;
}
