// CRC-16/CCITT-FALSE, COBS and little-endian helpers against known answers.
#include <doctest/doctest.h>
#include <string.h>

#include "eeec_protocol.h"

using namespace eeec::proto;

TEST_CASE("crc16 is CRC-16/CCITT-FALSE (check value 0x29B1)") {
    const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    CHECK(crc16(check, sizeof check) == 0x29B1);
    CHECK(crc16(check, 0) == 0xFFFF);  // init value, nothing fed
    // Incremental == one shot.
    CHECK(crc16(check + 4, 5, crc16(check, 4)) == 0x29B1);
}

struct CobsCase {
    const char* name;
    uint8_t raw[8];
    size_t raw_len;
    uint8_t enc[9];
    size_t enc_len;
};

TEST_CASE("cobs_encode/decode match the published examples") {
    // Examples from the COBS paper / common references.
    const CobsCase cases[] = {
        {"single zero", {0x00}, 1, {0x01, 0x01}, 2},
        {"two zeros", {0x00, 0x00}, 2, {0x01, 0x01, 0x01}, 3},
        {"zero inside", {0x11, 0x22, 0x00, 0x33}, 4, {0x03, 0x11, 0x22, 0x02, 0x33}, 5},
        {"no zero", {0x11, 0x22, 0x33, 0x44}, 4, {0x05, 0x11, 0x22, 0x33, 0x44}, 5},
        {"trailing zeros", {0x11, 0x00, 0x00, 0x00}, 4, {0x02, 0x11, 0x01, 0x01, 0x01}, 5},
    };
    for (const CobsCase& c : cases) {
        CAPTURE(c.name);
        uint8_t enc[16], dec[16];
        size_t n = cobs_encode(c.raw, c.raw_len, enc, sizeof enc);
        REQUIRE(n == c.enc_len);
        CHECK(memcmp(enc, c.enc, n) == 0);
        for (size_t i = 0; i < n; ++i) CHECK(enc[i] != 0);
        size_t m = 0;
        REQUIRE(cobs_decode(enc, n, dec, sizeof dec, &m));
        CHECK(m == c.raw_len);
        CHECK(memcmp(dec, c.raw, m) == 0);
    }
}

TEST_CASE("cobs handles 254-byte blocks and rejects malformed input") {
    uint8_t raw[300], enc[310], dec[300];
    for (size_t i = 0; i < sizeof raw; ++i) raw[i] = static_cast<uint8_t>(i % 255 + 1);  // no zero
    size_t n = cobs_encode(raw, sizeof raw, enc, sizeof enc);
    CHECK(n == sizeof raw + 2);  // one 0xFF block + one short block
    CHECK(enc[0] == 0xFF);
    size_t m = 0;
    REQUIRE(cobs_decode(enc, n, dec, sizeof dec, &m));
    CHECK(m == sizeof raw);
    CHECK(memcmp(dec, raw, m) == 0);

    const uint8_t runs_past[] = {0x05, 0x11, 0x22};
    CHECK_FALSE(cobs_decode(runs_past, sizeof runs_past, dec, sizeof dec, &m));
    const uint8_t zero_inside[] = {0x03, 0x00, 0x22};
    CHECK_FALSE(cobs_decode(zero_inside, sizeof zero_inside, dec, sizeof dec, &m));
    CHECK_FALSE(cobs_decode(runs_past, 0, dec, sizeof dec, &m));
    CHECK(cobs_encode(raw, 10, enc, 5) == 0);  // output too small: refused, not overrun
}

TEST_CASE("little-endian helpers round-trip signed extremes") {
    uint8_t b[4];
    put_i16(b, -32768);
    CHECK(b[0] == 0x00);
    CHECK(b[1] == 0x80);
    CHECK(get_i16(b) == -32768);
    put_i16(b, -1);
    CHECK(get_i16(b) == -1);
    put_i32(b, -2147483647 - 1);
    CHECK(get_i32(b) == -2147483647 - 1);
    put_i32(b, 0x12345678);
    CHECK(b[0] == 0x78);
    CHECK(b[3] == 0x12);
    CHECK(get_u32(b) == 0x12345678UL);
    put_i8(b, -128);
    CHECK(get_i8(b) == -128);
}
