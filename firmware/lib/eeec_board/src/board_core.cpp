#include "board_core.h"

#include <Arduino.h>
#include <avr/wdt.h>

#include "board_boot.h"
#include "board_config.h"
#include "link_policy.h"

// The build passes the git commit (first 8 hex digits); 0 = unknown.
#ifndef EEEC_BUILD_ID
#define EEEC_BUILD_ID 0
#endif
#ifndef EEEC_FW_MAJOR
#define EEEC_FW_MAJOR 0
#define EEEC_FW_MINOR 1
#define EEEC_FW_PATCH 0
#endif

namespace eeec {

namespace P = proto;

BoardCore::BoardCore(P::BoardRole role, ConfigStore& config)
    : role_(role),
      config_(config),
      seq_(0),
      heartbeat_(EEEC_HEARTBEAT_MS),
      now_ms_(0),
      last_loop_us_(0),
      loop_max_us_(0),
      tx_dropped_(0),
      rx_overruns_(0),
      reported_mismatches_(0),
      reported_overruns_(0),
      reported_dropped_(0),
      last_dropped_id_(0),
      config_policy_(0),
      refused_(0),
      reported_refused_(0),
      last_refused_(0),
      rx_budget_(RX_BYTES_PER_PASS),
      frame_budget_(FRAMES_PER_PASS) {}

void BoardCore::begin(uint32_t baud) {
    Serial.begin(baud);
    // a lone delimiter flushes whatever partial frame the host's decoder holds
    Serial.write(static_cast<uint8_t>(0));
    send_identify();
    event(P::EventCode::boot, reset_cause());
    free_ram_min();   // the one full scan of the painted RAM (~8 ms), before any traffic matters
    last_loop_us_ = micros();
    heartbeat_.restart(millis(), EEEC_HEARTBEAT_MS);
}

bool BoardCore::tx_room() const {
    return Serial.availableForWrite() >= static_cast<int>(P::MAX_ENCODED);
}

bool BoardCore::write(const uint8_t* buf, size_t n, bool droppable, uint8_t msg_id) {
    if (droppable && static_cast<size_t>(Serial.availableForWrite()) < n) {
        ++tx_dropped_;
        last_dropped_id_ = msg_id;
        return false;
    }
    Serial.write(buf, n);
    ++seq_;
    return true;
}

void BoardCore::event(P::EventCode code, uint32_t detail) {
    P::Event e = P::Event();
    e.board_time_ms = millis();
    e.code = code;
    e.detail = detail;
    send(e, false);
}

void BoardCore::send_identify() {
    P::Identify m = P::Identify();
    m.role = role_;
    m.fw_major = EEEC_FW_MAJOR;
    m.fw_minor = EEEC_FW_MINOR;
    m.fw_patch = EEEC_FW_PATCH;
    m.build_id = EEEC_BUILD_ID;
    m.schema_hash = P::SCHEMA_HASH;
    m.reset_cause = static_cast<P::ResetCause>(reset_cause());
    send(m, false);
}

void BoardCore::send_heartbeat() {
    const P::DecoderCounters& k = dec_.counters();
    P::Heartbeat m = P::Heartbeat();
    m.uptime_ms = millis();
    m.rx_ok = static_cast<uint16_t>(k.frames_ok);
    m.rx_errors = static_cast<uint16_t>(k.rejected());
    m.loop_max_us = loop_max_us_;
    m.free_ram = free_ram_min();
    if (send(m, true)) { loop_max_us_ = 0; }
}

void BoardCore::send_link_counters() {
    const P::DecoderCounters& k = dec_.counters();
    P::LinkCounters m = P::LinkCounters();
    m.frames_ok = k.frames_ok;
    m.crc_errors = k.crc_errors;
    m.cobs_errors = k.cobs_errors;
    m.length_errors = k.length_errors;
    m.oversize = k.oversize;
    m.schema_mismatches = k.schema_mismatches;
    m.unknown_ids = k.unknown_ids;
    m.invalid_fields = k.invalid_fields;
    m.seq_gaps = k.seq_gaps;
    m.seq_lost = k.seq_lost;
    m.resyncs = k.resyncs;
    m.rx_overruns = rx_overruns_;
    m.tx_dropped = tx_dropped_;
    m.refused = refused_;
    m.last_foreign_schema = dec_.last_foreign_schema();
    send(m, false);
}

void BoardCore::tick(uint32_t now_ms) {
    wdt_reset();
    now_ms_ = now_ms;
    rx_budget_ = RX_BYTES_PER_PASS;
    frame_budget_ = FRAMES_PER_PASS;
    const uint32_t now_us = micros();
    const uint32_t loop_us = elapsed(now_us, last_loop_us_);
    last_loop_us_ = now_us;
    if (loop_us > loop_max_us_) { loop_max_us_ = loop_us > 0xFFFFu ? 0xFFFFu : static_cast<uint16_t>(loop_us); }

    if (heartbeat_.due(now_ms)) {
        send_heartbeat();
        // errors are reported once per heartbeat at most, so a flood of bad
        // frames cannot turn into a flood of events; and only while the TX
        // ring has room for them (events wait for room, the loop must not):
        // otherwise at a later heartbeat, the counts still add up
        const P::DecoderCounters& k = dec_.counters();
        if (!tx_room()) { return; }
        if (k.schema_mismatches != reported_mismatches_) {
            reported_mismatches_ = k.schema_mismatches;
            event(P::EventCode::schema_mismatch,
                  (static_cast<uint32_t>(dec_.last_foreign_schema()) << 16) | P::SCHEMA_HASH16);
        }
        if (rx_overruns_ != reported_overruns_ && tx_room()) {
            event(P::EventCode::rx_overrun, rx_overruns_ - reported_overruns_);
            reported_overruns_ = rx_overruns_;
        }
        if (tx_dropped_ != reported_dropped_ && tx_room()) {
            reported_dropped_ = tx_dropped_;
            event(P::EventCode::tx_dropped, last_dropped_id_);
        }
        if (refused_ != reported_refused_ && tx_room()) {
            const uint32_t n = refused_ - reported_refused_;
            reported_refused_ = refused_;
            event(P::EventCode::frame_refused, ((n > 0xFFFFu ? 0xFFFFu : n) << 16) | last_refused_);
        }
    }
}

bool BoardCore::next_frame() {
    while (rx_budget_ > 0 && frame_budget_ > 0) {
        // the next frame may want a reply, and replies wait for TX room: read on only while
        // the longest one fits, so that none waits. A host that asks faster than the line
        // carries the answers fills the RX ring instead (lost bytes: rx_overruns).
        if (!tx_room()) { return false; }
        const int avail = Serial.available();
        if (avail <= 0) { return false; }
        --rx_budget_;
        // HardwareSerial drops bytes silently once its ring is full: a full
        // ring is the only sign that some may have been lost
        if (avail >= SERIAL_RX_BUFFER_SIZE - 1) { ++rx_overruns_; }
        if (!dec_.feed(static_cast<uint8_t>(Serial.read()))) { continue; }
        --frame_budget_;
        if (frame_policy(dec_.sender(), dec_.msg_id()) != POLICY_OK) {
            refuse();
            if (dec_.msg_id() == P::ConfigSet::ID) {
                P::ConfigSet c;
                if (dec_.get(c)) { reply_config(static_cast<uint8_t>(c.key), CFG_NOT_PERMITTED); }
            }
            continue;
        }
        if (!handle_common()) { return true; }
    }
    return false;
}

void BoardCore::reply_config(uint8_t key, uint8_t result) {
    P::ConfigValue v = P::ConfigValue();
    v.key = static_cast<P::ConfigKey>(key);
    v.value = config_.get(key);  // the value in force (unchanged when rejected)
    v.status = static_cast<P::ConfigStatus>(config_status(result));
    send(v, false);
}

void BoardCore::refuse() {
    ++refused_;
    last_refused_ = static_cast<uint16_t>((static_cast<uint16_t>(dec_.sender()) << 8) | dec_.msg_id());
}

bool BoardCore::handle_common() {
    switch (dec_.msg_id()) {
        case P::Request::ID: {
            P::Request r;
            if (!dec_.get(r)) { return true; }
            if (r.message_id == P::Identify::ID) { send_identify(); return true; }
            if (r.message_id == P::Heartbeat::ID) { send_heartbeat(); return true; }
            if (r.message_id == P::LinkCounters::ID) { send_link_counters(); return true; }
            return false;  // board-specific (MotorStatus) or unknown: the sketch decides
        }
        case P::ConfigSet::ID: {
            P::ConfigSet c;
            if (!dec_.get(c)) { return true; }
            const uint8_t key = static_cast<uint8_t>(c.key);
            uint8_t r = config_.has(key) && config_policy_ ? config_policy_(key) : static_cast<uint8_t>(CFG_OK);
            if (r != CFG_OK) {
                refuse();
            } else {
                r = config_.set(key, c.value);
            }
            reply_config(key, r);
            if (r == CFG_OK) { event(P::EventCode::config_changed, key); }
            return true;
        }
        case P::ConfigGet::ID: {
            P::ConfigGet c;
            if (!dec_.get(c)) { return true; }
            const uint8_t key = static_cast<uint8_t>(c.key);
            reply_config(key, config_.has(key) ? CFG_OK : CFG_UNKNOWN_KEY);
            return true;
        }
        case P::Identify::ID:   // the host introduces itself
        case P::Heartbeat::ID:  // the host is alive (the motor board's timeout is on MotorCommand)
            return true;
        default:
            return false;
    }
}

}  // namespace eeec
