#include "peer_link.h"

namespace eeec {

namespace P = proto;

PeerLink::PeerLink(HardwareSerial& port, P::BoardRole self, P::BoardRole peer, uint8_t accepted_id)
    : port_(port),
      self_(self),
      peer_(peer),
      accepted_id_(accepted_id),
      tx_(),
      seq_(0),
      accepted_(0),
      refused_(0),
      tx_dropped_(0),
      rx_overruns_(0) {}

void PeerLink::begin(uint32_t baud) {
    port_.begin(baud);
    // a lone delimiter ends whatever partial frame the peer's decoder holds
    port_.write(static_cast<uint8_t>(0));
}

bool PeerLink::next_frame(uint16_t max_bytes) {
    for (uint16_t n = 0; n < max_bytes; ++n) {
        const int avail = port_.available();
        if (avail <= 0) { return false; }
        if (avail >= SERIAL_RX_BUFFER_SIZE - 1) { ++rx_overruns_; }
        if (!dec_.feed(static_cast<uint8_t>(port_.read()))) { continue; }
        if (dec_.sender() == static_cast<uint8_t>(peer_) && dec_.msg_id() == accepted_id_) {
            ++accepted_;
            return true;
        }
        ++refused_;
    }
    return false;
}

bool PeerLink::write(const uint8_t* buf, size_t n) {
    if (static_cast<size_t>(port_.availableForWrite()) < n) {
        ++tx_dropped_;
        return false;
    }
    port_.write(buf, n);
    ++seq_;
    return true;
}

}  // namespace eeec
