// What both boards do the same way: the serial link (COBS frames of the
// generated protocol), Identify at boot and on request, a heartbeat about
// once a second, link counters, Event reports, config get/set against the
// board's ConfigStore, loop timing and the watchdog.
//
// The sketch calls tick() once per loop() and drains next_frame(), which
// handles the common messages itself and hands back only the ones the board
// must deal with (MotorCommand, a Request for MotorStatus, ...).
//
// Who may do what (link_policy.h): a MotorCommand or ConfigSet whose sender is
// not the host is refused here, before the sketch sees it; a ConfigSet the
// sketch's config policy refuses (a safety key while armed) likewise. Refusals
// are counted (LinkCounters.refused) and reported once per heartbeat at most
// (Event frame_refused); a refused ConfigSet is answered with its status.
#ifndef EEEC_BOARD_CORE_H
#define EEEC_BOARD_CORE_H

#include <stdint.h>

#include "config_store.h"
#include "eeec_protocol.h"
#include "eeec_time.h"

namespace eeec {

class BoardCore {
public:
    // Work per loop pass on the host port, so that a sustained byte burst
    // cannot hold the loop inside the decoder (the board's logic steps every
    // pass): 64 bytes is the UART ring, 5.6 ms of bytes at 115200 baud, far
    // more than arrive during one pass; a few frames is more than the host
    // sends per pass.
    static const uint8_t RX_BYTES_PER_PASS = 64;
    static const uint8_t FRAMES_PER_PASS = 4;

    // May a setting change now? CFG_OK, or the CFG_* refusal (e.g. CFG_LOCKED).
    typedef uint8_t (*ConfigPolicy)(uint8_t key);

    BoardCore(proto::BoardRole role, ConfigStore& config);
    void set_config_policy(ConfigPolicy policy) { config_policy_ = policy; }

    // Serial.begin, then Identify and Event(boot) frames.
    void begin(uint32_t baud);
    // Once per loop(): watchdog, loop timing, heartbeat, pending events.
    void tick(uint32_t now_ms);
    // Reads the UART; true when a frame the board must handle is ready
    // (see frame()). Common messages are handled inside and not returned.
    // Within one pass (from tick() to tick()) it reads at most
    // RX_BYTES_PER_PASS bytes and decodes at most FRAMES_PER_PASS frames,
    // and reads nothing while the TX ring lacks room for a reply (replies
    // wait for room: they must not); the rest waits in the UART ring.
    bool next_frame();
    const proto::FrameDecoder& frame() const { return dec_; }

    // Sending. Streams (readings, status, heartbeat) are droppable: when the
    // TX buffer lacks room they are dropped and counted instead of stalling
    // the loop. Replies and events wait for room (a few ms at most).
    template <class M>
    bool send(const M& m, bool droppable) {
        const size_t n = proto::encode(m, seq_, tx_, sizeof tx_, static_cast<uint8_t>(role_));
        return n && write(tx_, n, droppable, M::ID);
    }
    void event(proto::EventCode code, uint32_t detail);
    void send_identify();
    void send_heartbeat();
    void send_link_counters();

    uint32_t tx_dropped() const { return tx_dropped_; }
    uint32_t rx_overruns() const { return rx_overruns_; }
    uint32_t refused() const { return refused_; }

private:
    bool write(const uint8_t* buf, size_t n, bool droppable, uint8_t msg_id);
    // the TX ring has room for the longest frame: sending one now does not wait
    bool tx_room() const;
    bool handle_common();
    void reply_config(uint8_t key, uint8_t result);
    void refuse();

    proto::BoardRole role_;
    ConfigStore& config_;
    proto::FrameDecoder dec_;
    uint8_t tx_[proto::MAX_ENCODED];
    uint8_t seq_;
    Periodic heartbeat_;
    uint32_t now_ms_;
    uint32_t last_loop_us_;
    uint16_t loop_max_us_;
    uint32_t tx_dropped_;
    uint32_t rx_overruns_;
    uint32_t reported_mismatches_;
    uint32_t reported_overruns_;
    uint32_t reported_dropped_;
    uint8_t last_dropped_id_;
    ConfigPolicy config_policy_;
    uint32_t refused_;
    uint32_t reported_refused_;
    uint16_t last_refused_;   // sender << 8 | msg_id
    uint8_t rx_budget_;       // bytes and frames left in this loop pass
    uint8_t frame_budget_;
};

}  // namespace eeec

#endif
