// Messages, golden vectors, the streaming decoder and its counters.
#include <doctest/doctest.h>
#include <string.h>

#include "golden_vectors.h"

using namespace eeec::proto;
using namespace eeec::golden;

namespace {

struct Feeder {
    FrameDecoder dec;
    int frames = 0;
    uint8_t last_id = 0;
    void feed(const uint8_t* p, size_t n) {
        for (size_t i = 0; i < n; ++i)
            if (dec.feed(p[i])) {
                ++frames;
                last_id = dec.msg_id();
            }
    }
};

template <class M>
void check_golden(const M& sample, uint8_t sender, uint8_t seq, const uint8_t* frame, size_t frame_len) {
    uint8_t out[MAX_ENCODED];
    size_t n = encode(sample, seq, out, sizeof out, sender);
    REQUIRE(n == frame_len);
    CHECK(memcmp(out, frame, n) == 0);  // C++ encoder == generator's reference encoder
    FrameDecoder dec;
    bool ready = false;
    for (size_t i = 0; i < frame_len; ++i) ready = dec.feed(frame[i]);
    REQUIRE(ready);
    CHECK(dec.sender() == sender);
    CHECK(dec.seq() == seq);
    M got = M();
    REQUIRE(dec.get(got));
    CHECK(got == sample);
    CHECK(dec.counters().frames_ok == 1);
    CHECK(dec.counters().rejected() == 0);
    // Shortened capacity: refused, never written past.
    uint8_t small[MAX_ENCODED + 4];
    memset(small, 0xAA, sizeof small);
    CHECK(encode(sample, seq, small, frame_len - 1, sender) == 0);
    CHECK(small[frame_len - 1] == 0xAA);
}

}  // namespace

TEST_CASE("every message's golden frame encodes and decodes byte-exactly") {
    SUBCASE("Identify") { check_golden(identify_sample, identify_sender, identify_seq, identify_frame, sizeof identify_frame); }
    SUBCASE("Heartbeat") { check_golden(heartbeat_sample, heartbeat_sender, heartbeat_seq, heartbeat_frame, sizeof heartbeat_frame); }
    SUBCASE("Request") { check_golden(request_sample, request_sender, request_seq, request_frame, sizeof request_frame); }
    SUBCASE("LinkCounters") { check_golden(link_counters_sample, link_counters_sender, link_counters_seq, link_counters_frame, sizeof link_counters_frame); }
    SUBCASE("Event") { check_golden(event_sample, event_sender, event_seq, event_frame, sizeof event_frame); }
    SUBCASE("SonarReadings") { check_golden(sonar_readings_sample, sonar_readings_sender, sonar_readings_seq, sonar_readings_frame, sizeof sonar_readings_frame); }
    SUBCASE("MotorCommand") { check_golden(motor_command_sample, motor_command_sender, motor_command_seq, motor_command_frame, sizeof motor_command_frame); }
    SUBCASE("MotorStatus") { check_golden(motor_status_sample, motor_status_sender, motor_status_seq, motor_status_frame, sizeof motor_status_frame); }
    SUBCASE("ConfigSet") { check_golden(config_set_sample, config_set_sender, config_set_seq, config_set_frame, sizeof config_set_frame); }
    SUBCASE("ConfigGet") { check_golden(config_get_sample, config_get_sender, config_get_seq, config_get_frame, sizeof config_get_frame); }
    SUBCASE("ConfigValue") { check_golden(config_value_sample, config_value_sender, config_value_seq, config_value_frame, sizeof config_value_frame); }
}

TEST_CASE("the Identify sample carries the full schema hash") {
    CHECK(identify_sample.schema_hash == SCHEMA_HASH);
    CHECK((SCHEMA_HASH & 0xFFFFu) == SCHEMA_HASH16);
}

TEST_CASE("each golden bad frame is rejected for its stated reason and counted once") {
    for (size_t i = 0; i < bad_frame_count; ++i) {
        const BadFrame& b = bad_frames[i];
        CAPTURE(b.name);
        Feeder f;
        f.feed(b.bytes, b.len);
        CHECK(f.frames == 0);
        CHECK(f.dec.last_error() == b.error);
        CHECK(f.dec.counters().rejected() == 1);
        CHECK(f.dec.counters().frames_ok == 0);
    }
}

TEST_CASE("golden streams give the expected messages and counters") {
    for (size_t s = 0; s < stream_count; ++s) {
        const Stream& st = streams[s];
        CAPTURE(st.name);
        FrameDecoder dec;
        uint8_t ids[8];
        uint8_t n = 0;
        for (size_t i = 0; i < st.len; ++i)
            if (dec.feed(st.bytes[i]) && n < 8) ids[n++] = dec.msg_id();
        REQUIRE(n == st.expected_count);
        for (uint8_t k = 0; k < n; ++k) CHECK(ids[k] == st.expected_ids[k]);
        const DecoderCounters& c = dec.counters();
        const DecoderCounters& e = st.counters;
        CHECK(c.frames_ok == e.frames_ok);
        CHECK(c.crc_errors == e.crc_errors);
        CHECK(c.cobs_errors == e.cobs_errors);
        CHECK(c.length_errors == e.length_errors);
        CHECK(c.oversize == e.oversize);
        CHECK(c.schema_mismatches == e.schema_mismatches);
        CHECK(c.unknown_ids == e.unknown_ids);
        CHECK(c.invalid_fields == e.invalid_fields);
        CHECK(c.seq_gaps == e.seq_gaps);
        CHECK(c.seq_lost == e.seq_lost);
        CHECK(c.resyncs == e.resyncs);
    }
}

TEST_CASE("a wrong schema hash is refused and both hashes can be reported") {
    uint8_t p[SonarReadings::PAYLOAD_SIZE];
    pack(sonar_readings_sample, p);
    uint8_t out[MAX_ENCODED];
    const uint16_t foreign = static_cast<uint16_t>(SCHEMA_HASH16 ^ 0x0101u);
    size_t n = encode_frame(SonarReadings::ID, p, sizeof p, 1, 3, out, sizeof out, foreign);
    Feeder f;
    f.feed(out, n);
    CHECK(f.frames == 0);
    CHECK(f.dec.counters().schema_mismatches == 1);
    CHECK(f.dec.last_foreign_schema() == foreign);
    CHECK(f.dec.last_foreign_sender() == 1);
    CHECK(f.dec.last_error() == FrameError::schema_mismatch);
}

TEST_CASE("resync: every valid frame after garbage is recovered at the next delimiter") {
    uint8_t frame[MAX_ENCODED];
    const size_t n = encode(motor_command_sample, 0, frame, sizeof frame, 3);
    Feeder f;
    uint32_t lcg = 12345;
    int sent = 0;
    for (int round = 0; round < 200; ++round) {
        // Garbage of random length, possibly containing zeros, then a delimiter, then a frame.
        int glen = static_cast<int>((lcg = lcg * 1103515245u + 12345u) >> 24) % 90;
        for (int i = 0; i < glen; ++i) {
            lcg = lcg * 1103515245u + 12345u;
            uint8_t b = static_cast<uint8_t>(lcg >> 16);
            f.feed(&b, 1);
        }
        const uint8_t zero = 0;
        f.feed(&zero, 1);
        f.feed(frame, n);
        ++sent;
    }
    CHECK(f.frames == sent);  // random garbage never fakes a frame (CRC) and never eats the next one
    CHECK(f.last_id == MotorCommand::ID);
}

TEST_CASE("oversize frames are dropped, counted once, and the next frame survives") {
    Feeder f;
    uint8_t junk[300];
    memset(junk, 0x42, sizeof junk);
    f.feed(junk, sizeof junk);
    CHECK(f.dec.counters().oversize == 1);
    uint8_t frame[MAX_ENCODED];
    size_t n = encode(heartbeat_sample, 1, frame, sizeof frame, 2);
    f.feed(frame, n);  // its leading delimiter ends the oversize chunk, so the frame survives
    f.feed(frame, n);
    CHECK(f.frames == 2);
    CHECK(f.dec.counters().oversize == 1);
    CHECK(f.dec.counters().resyncs == 1);
}

TEST_CASE("a frame of exactly MAX_PAYLOAD is accepted by the framing, one more byte is oversize") {
    uint8_t payload[MAX_PAYLOAD + 1];
    memset(payload, 0x11, sizeof payload);
    uint8_t out[MAX_ENCODED + 8];
    size_t n = encode_frame(0xEE, payload, MAX_PAYLOAD, 1, 0, out, sizeof out);
    REQUIRE(n > 0);
    CHECK(n <= MAX_ENCODED);
    Feeder f;
    f.feed(out, n);
    CHECK(f.dec.last_error() == FrameError::unknown_id);  // framing fine; the id is just not ours
    CHECK(f.dec.counters().oversize == 0);
    CHECK(encode_frame(0xEE, payload, MAX_PAYLOAD + 1, 1, 0, out, sizeof out) == 0);
}

TEST_CASE("sequence gaps are tracked per sender") {
    uint8_t out[MAX_ENCODED];
    Feeder f;
    const uint8_t seqs_thalamus[] = {250, 251, 252, 255, 0, 1};  // one gap of 2, wraps cleanly
    for (size_t i = 0; i < sizeof seqs_thalamus; ++i) {
        size_t n = encode(sonar_readings_sample, seqs_thalamus[i], out, sizeof out, 1);
        f.feed(out, n);
        n = encode(motor_status_sample, static_cast<uint8_t>(i), out, sizeof out, 2);  // motor: no gaps
        f.feed(out, n);
    }
    CHECK(f.frames == 12);
    CHECK(f.dec.counters().seq_gaps == 1);
    CHECK(f.dec.counters().seq_lost == 2);
}

TEST_CASE("unpack rejects invalid fields; encode still frames them for testing peers") {
    MotorCommand c = motor_command_sample;
    CHECK(is_valid(c));
    c.throttle_permille = 1001;
    CHECK_FALSE(is_valid(c));
    c.throttle_permille = -1000;
    CHECK(is_valid(c));
    FearState fs = FearState();
    fs.level = 5;
    CHECK_FALSE(is_valid(fs));
    fs.level = 4;
    fs.intensity_permille = 1001;
    CHECK_FALSE(is_valid(fs));
    fs.intensity_permille = 1000;
    CHECK(is_valid(fs));
    c.mode = static_cast<MotorMode>(9);
    CHECK_FALSE(is_valid(c));
    uint8_t out[MAX_ENCODED];
    size_t n = encode(c, 0, out, sizeof out, 3);
    Feeder f;
    f.feed(out, n);
    CHECK(f.frames == 0);
    CHECK(f.dec.counters().invalid_fields == 1);
}

TEST_CASE("ConfigKey is open: unknown keys decode so the board can answer unknown_key") {
    ConfigGet g = ConfigGet();
    g.key = static_cast<ConfigKey>(200);
    uint8_t out[MAX_ENCODED];
    size_t n = encode(g, 0, out, sizeof out, 3);
    FrameDecoder dec;
    bool ready = false;
    for (size_t i = 0; i < n; ++i) ready = dec.feed(out[i]);
    REQUIRE(ready);
    ConfigGet got;
    REQUIRE(dec.get(got));
    ConfigKeyInfo info;
    CHECK_FALSE(config_key_info(got.key, info));
    CHECK(config_key_index(got.key) == -1);
    REQUIRE(config_key_info(ConfigKey::command_timeout_ms, info));
    CHECK(info.min_value <= info.default_value);
    CHECK(info.default_value <= info.max_value);
    for (uint8_t i = 0; i < CONFIG_KEY_COUNT; ++i) CHECK(config_key_index(config_key_at(i)) == i);
}

TEST_CASE("get() refuses a message of another type") {
    FrameDecoder dec;
    for (size_t i = 0; i < sizeof heartbeat_frame; ++i) dec.feed(heartbeat_frame[i]);
    SonarReadings s;
    CHECK_FALSE(dec.get(s));
    Heartbeat h;
    CHECK(dec.get(h));
}
