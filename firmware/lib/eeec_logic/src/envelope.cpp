#include "envelope.h"

#include "eeec_time.h"
#include "sonar.h"

namespace eeec {

const uint16_t Envelope::NONE;
const uint8_t Envelope::RING;

namespace {
// the speed window: edges within it give the mean speed at an edge
const uint32_t SPEED_WINDOW_MS = 100;
// two frames whose front trigger times (frame time less age, ms-rounded, plus the link's jitter)
// are this close carry the same measurement; front pings are >= 60 ms apart
const uint32_t SAME_TRIGGER_MS = 20;
// a wheel driven at this speed or more that stops ticking is a silent encoder well before the stall
// time: slowing at most at the brake's rate it reaches its next edge (<= one tick on) within
// 2 ticks / speed; 3 x that allows slots of uneven width
const uint32_t SILENT_CHECK_MM_S = 500;
const uint32_t SILENT_TICKS = 3;

// The sensor heard an echo: a distance, a near object, or an echo beyond the range.
bool heard(uint8_t status) {
    return status == SONAR_OK || status == SONAR_TOO_CLOSE || status == SONAR_OUT_OF_RANGE;
}
// A working sensor answered (an echo, or "nothing heard"); no_echo (the line never
// rose) and timeout (stuck high) are the sensor or its wiring failing.
bool answered(uint8_t status) { return heard(status) || status == SONAR_NO_TARGET; }

uint16_t abs16(int16_t v) { return static_cast<uint16_t>(v < 0 ? -static_cast<int32_t>(v) : v); }
uint16_t sat16(uint32_t v) { return v >= Envelope::NONE ? static_cast<uint16_t>(Envelope::NONE - 1u) : static_cast<uint16_t>(v); }
}  // namespace

Envelope::Envelope(const EnvelopeLimits& l) : lim_(l) { boot(0); }

void Envelope::boot(uint32_t now_ms) {
    have_answer_ = false;
    answer_ms_ = now_ms;
    failed_ = false;
    have_trigger_ = false;
    trigger_ms_ = now_ms;
    taken_status_ = 0;
    taken_mm_ = 0;
    echo_age_ms_ = NONE;  // no frame yet: nothing known to be heard
    echo_rx_ms_ = now_ms;
    have_range_ = false;
    range_mm_ = 0;
    track_ = TRACK_NONE;
    track_gap_mm_ = 0;
    track_ticks_ = 0;
    have_opening_ = false;
    opening_mm_s_ = 0;
    last_ok_ = false;
    echo_ms_ = now_ms;
    echo_mm_ = 0;
    same_count_ = 0;
    same_mm_ = 0;
    same_gap_mm_ = 0;
    same_ticks_ = 0;
    have_ticks_ = false;
    ticks_ = 0;
    edges_ = 0;
    for (uint8_t i = 0; i < RING; ++i) {
        edge_ms_[i] = now_ms;
        edge_ticks_[i] = 0;
    }
    edge_head_ = 0;
    last_edge_ms_ = now_ms;
    // unknown at power-on (a watchdog reset may come while moving): the cap, decaying
    // with the time without an edge as for any silent encoder that is not driven
    meas_mm_s_ = lim_.speed_cap_mm_s;
    growth_um_s_ = 0;
    peak_applied_ = 0;
    driven_ = false;
    drive_end_ms_ = now_ms;
    above_ = false;
    above_ms_ = now_ms;
    stall_sum_ms_ = 0;
    low_mm_s_ = 0;
    driven_since_edge_ = false;
    drive_sign_ = 0;
    drive_dir_ = 0;
    bound_duty_ = 0;
    bound_um_s_ = 0;
    bound_um_ = 0;
    stepped_ = false;
    last_clip_ms_ = now_ms;
    rule_ = ENV_NONE;
    held_rule_ = ENV_NONE;
    held_ms_ = now_ms;
    creep_cut_ = false;
}

void Envelope::front(const FrontReading& r, uint32_t now_ms) {
    range_mm_ = r.range_mm;
    have_range_ = true;
    // every frame carries the thalamus's own echo age (its memory since it powered on)
    echo_age_ms_ = r.echo_age_ms;
    echo_rx_ms_ = now_ms;
    if (r.age_ms == NONE) { return; }  // no front measurement since the thalamus booted
    // A measurement is known by its trigger time (frame time less its age). Every frame repeats
    // the front's newest one with its age, so a side frame brings in one whose own frame was lost
    // (a measurement, not a frame, is what is fresh); older by its age, so judged older.
    const uint32_t trigger_ms = now_ms - r.age_ms;
    const uint32_t ahead = elapsed(trigger_ms, trigger_ms_);
    const bool newer = !have_trigger_ || (ahead > SAME_TRIGGER_MS && ahead < 0x80000000u);
    // a fresh frame is news unless it is the last one again (a duplicated frame: one measurement)
    const bool again = have_trigger_ && ahead <= SAME_TRIGGER_MS && r.status == taken_status_ &&
                       r.distance_mm == taken_mm_;
    if (r.fresh ? again : !newer) { return; }  // a measurement already taken: not news
    taken_status_ = r.status;
    taken_mm_ = r.distance_mm;
    have_trigger_ = true;
    trigger_ms_ = trigger_ms;
    const uint32_t taken_ms = r.fresh ? now_ms : trigger_ms;
    // no_echo (the line never rose) and timeout (stuck high) are the sensor failing, from the
    // first one: a working HC-SR04 that hears nothing answers its no-target pulse (no_target)
    failed_ = !answered(r.status);
    if (!failed_) {
        have_answer_ = true;
        answer_ms_ = taken_ms;
    }
    if (r.status != SONAR_OK && r.status != SONAR_TOO_CLOSE) {
        same_count_ = 0;
        last_ok_ = false;
    }
    if (r.status == SONAR_OK || r.status == SONAR_TOO_CLOSE) {
        track_ = TRACK_OBJECT;
        uint32_t gap = r.status == SONAR_OK ? r.distance_mm : 0u;
        if (!r.fresh) {
            // what the ego may have closed since the trigger, at the worst plausible speed
            const uint32_t closed = speed_mm_s(now_ms) * r.age_ms / 1000u + 1u;
            gap = gap > closed ? gap - closed : 0u;
        }
        // the object's opening speed from the previous front measurement, if that read ok too
        // (a gap change over 20-300 ms; else unknown: the vanish test takes the speed cap)
        const uint32_t since = elapsed(taken_ms, echo_ms_);
        have_opening_ = r.status == SONAR_OK && last_ok_ && since >= SAME_TRIGGER_MS &&
                        since <= 2u * lim_.front_stale_ms;
        if (have_opening_) {
            opening_mm_s_ = (static_cast<int32_t>(gap) - static_cast<int32_t>(echo_mm_)) * 1000 /
                            static_cast<int32_t>(since);
        }
        last_ok_ = r.status == SONAR_OK;
        echo_ms_ = taken_ms;
        echo_mm_ = static_cast<uint16_t>(gap);
        track_gap_mm_ = static_cast<uint16_t>(gap);
        track_ticks_ = ticks_;
        // the same millimetre again: a real echo carries millimetres of noise, a frozen sensor or
        // filter none. From frozen_pings in a row on, if the wheel turned since the first of them, the
        // reading is not trusted: dead-reckoned (as a vanished object, stationary) from the first
        // until the value changes (at rest a still scene repeats itself: nothing contradicts it)
        if (r.status == SONAR_OK && same_count_ > 0 && r.distance_mm == same_mm_) {
            if (same_count_ < 0xFFu) { ++same_count_; }
        } else if (r.status == SONAR_OK) {
            same_count_ = 1;
            same_mm_ = r.distance_mm;
            same_gap_mm_ = track_gap_mm_;
            same_ticks_ = ticks_;
        } else {
            same_count_ = 0;  // too_close
        }
        if (same_count_ >= lim_.frozen_pings && ticks_ != same_ticks_) {
            track_ = TRACK_VANISHED;
            track_gap_mm_ = same_gap_mm_;
            track_ticks_ = same_ticks_;
        }
    } else if (r.status == SONAR_OUT_OF_RANGE) {
        track_ = TRACK_NONE;  // heard beyond the range: nothing within it
    } else if (track_ == TRACK_OBJECT) {
        // no_echo, no_target, timeout: the object can have left the beam since the last ping
        // only if it was within what it moves away in one front-ping interval (a leader pulling
        // away at up to the speed cap for front_stale_ms) of the range's edge. From nearer it
        // is still there (a deaf or covered transducer): dead-reckoned as stationary until an
        // echo. A vanished object stays so until an echo says otherwise.
        // With the object's opening speed known (its last two echoes), the edge is what it can have
        // opened by the next report: an object that was closing in (a stopped car, an obstacle)
        // cannot have left by the range however near the edge it was.
        if (have_opening_) {
            const int32_t far = static_cast<int32_t>(track_gap_mm_) + vanish_opening_mm(lim_, opening_mm_s_);
            track_ = far > static_cast<int32_t>(range_mm_) ? TRACK_NONE : TRACK_VANISHED;
        } else {
            const uint32_t leave_mm = vanish_leave_mm(lim_);
            const uint32_t gap = gap_mm(now_ms);
            track_ = gap + leave_mm > range_mm_ ? TRACK_NONE : TRACK_VANISHED;
        }
    }
}

void Envelope::encoder(int32_t ticks, uint32_t now_ms) {
    if (!have_ticks_) {
        have_ticks_ = true;
        ticks_ = ticks;
        track_ticks_ = ticks;
        edge_ticks_[edge_head_] = ticks;
        edge_ms_[edge_head_] = now_ms;
        return;
    }
    if (ticks == ticks_) { return; }
    ticks_ = ticks;
    {
        // a lower bound of the speed at this edge: the mean since the previous one (seen at loop
        // passes: up to a pass longer; from the first sample, a partial tick) less what the brake
        // could have taken off over half of it
        const uint32_t gap_ms = elapsed(now_ms, edge_ms_[edge_head_]);
        const int32_t d1 = ticks - edge_ticks_[edge_head_];
        uint32_t whole = static_cast<uint32_t>(d1 < 0 ? -d1 : d1);
        if (edges_ == 0 && whole > 0) { --whole; }
        const uint32_t mean = whole > 0xFFFFu ? 0u : whole * lim_.um_per_tick / (gap_ms + 1u);
        const uint32_t span = gap_ms > 0xFFFFu ? 0xFFFFu : gap_ms;
        const uint32_t lost = static_cast<uint32_t>(lim_.brake_mm_s2) * span / 2000u;
        low_mm_s_ = mean > lost ? mean - lost : 0u;
        // the motion bound starts from the speed at this edge: driven in one direction all along,
        // the wheel slowed at most by back-EMF, rolling and drag (else the brake may have acted)
        const uint32_t fast = mean > 0xFFFFu ? 0xFFFFu : mean;
        // (over 10 s the bound is nothing anyway)
        const uint32_t slowed = span > 10000u ? fast : driven_slowing_mm_s2(fast) * span / 2000u;
        const uint32_t start = driven_since_edge_ ? (fast > slowed ? fast - slowed : 0u) : (low_mm_s_ > 0xFFFFu ? 0xFFFFu : low_mm_s_);
        bound_um_s_ = start * 1000u;
        bound_um_ = 0;
        driven_since_edge_ = true;
    }
    // the mean speed since the oldest edge within the window (or the previous edge),
    // an upper bound: edges are seen at loop passes, so the true time between them is
    // at least the seen time less one pass (1 ms)
    uint8_t ref = edge_head_;
    if (edges_ > 0) {
        for (uint8_t n = 1; n < RING && n <= edges_; ++n) {
            const uint8_t i = static_cast<uint8_t>((edge_head_ + RING - n) % RING);
            if (elapsed(now_ms, edge_ms_[i]) > SPEED_WINDOW_MS) { break; }
            ref = i;
        }
    }
    const uint32_t dt = elapsed(now_ms, edge_ms_[ref]);
    const int32_t dn = ticks - edge_ticks_[ref];
    const uint32_t n = static_cast<uint32_t>(dn < 0 ? -dn : dn);
    const uint32_t span = dt > 1u ? dt - 1u : 1u;
    // um / ms = mm/s; the mean lags the speed now by at most half the window of acceleration
    uint32_t v = n > 0xFFFFu ? 0xFFFFFFFFu / 2u : n * lim_.um_per_tick / span;
    if (peak_applied_ > 0) {
        v += static_cast<uint32_t>(lim_.drive_accel_mm_s2) * peak_applied_ / 1000u * dt / 2000u;
    }
    meas_mm_s_ = v;
    stall_sum_ms_ = 0;  // the wheel turns: the stall time starts again from this edge
    above_ms_ = now_ms;
    growth_um_s_ = 0;
    peak_applied_ = 0;
    last_edge_ms_ = now_ms;
    edge_head_ = static_cast<uint8_t>((edge_head_ + 1u) % RING);
    edge_ms_[edge_head_] = now_ms;
    edge_ticks_[edge_head_] = ticks;
    if (edges_ != 0xFFFFFFFFu) { ++edges_; }
}

uint32_t Envelope::measured_mm_s(uint32_t now_ms) const {
    uint32_t v = meas_mm_s_;
    if (!driven_) {
        // not driven since `since`: the speed can only have fallen, and a live encoder
        // would have ticked by now at more than one tick in that time
        const uint32_t a = elapsed(now_ms, last_edge_ms_);
        const uint32_t b = elapsed(now_ms, drive_end_ms_);
        const uint32_t since = a < b ? a : b;
        if (since > 0) {
            const uint32_t bound = lim_.um_per_tick / since;
            if (bound < v) { v = bound; }
        }
    }
    return v;
}

uint32_t Envelope::speed_mm_s(uint32_t now_ms) const {
    const uint32_t base = measured_mm_s(now_ms);
    const uint32_t worst = base + growth_um_s_ / 1000u;
    // a silent encoder under drive: the speed may have grown up to the cap (the cap rule
    // keeps it there), never beyond what was measured
    if (growth_um_s_ > 0 && worst > lim_.speed_cap_mm_s) {
        return base > lim_.speed_cap_mm_s ? base : lim_.speed_cap_mm_s;
    }
    return worst;
}

uint32_t Envelope::stopping_distance_mm(uint32_t v) const {
    if (v > 0xFFFFu) { v = 0xFFFFu; }
    const uint32_t reaction = v * lim_.reaction_ms / 1000u;
    const uint32_t a2 = 2u * (lim_.brake_mm_s2 ? lim_.brake_mm_s2 : 1u);
    const uint32_t braking = (v * v + a2 - 1u) / a2;  // rounded up
    return reaction + braking + lim_.margin_mm;
}

uint32_t Envelope::travelled_mm() const {
    const int32_t dn = ticks_ - track_ticks_;
    const uint32_t n = static_cast<uint32_t>(dn < 0 ? -dn : dn);  // any travel counts as toward it
    // one tick more: the wheel may be just short of the next edge
    return ((n + 1u) * lim_.um_per_tick + 999u) / 1000u;
}

uint16_t Envelope::gap_mm(uint32_t now_ms) const {
    (void)now_ms;
    if (track_ == TRACK_NONE) { return NONE; }
    const uint32_t t = travelled_mm();
    return t >= track_gap_mm_ ? 0 : sat16(track_gap_mm_ - t);
}

bool Envelope::deaf(uint32_t now_ms) const {
    // 65535 (nothing heard since the thalamus powered on, or no frame since our boot) and
    // 65534 (saturated) exceed the bound (static_assert in board_config.cpp); the age grows
    // with our own clock since the frame
    const uint32_t since = elapsed(now_ms, echo_rx_ms_);
    return since > lim_.no_echo_creep_ms || echo_age_ms_ > lim_.no_echo_creep_ms - since;
}

uint16_t Envelope::front_age_ms(uint32_t now_ms) const {
    return have_answer_ ? sat16(elapsed(now_ms, answer_ms_)) : NONE;
}

uint32_t Envelope::driven_slowing_mm_s2(uint32_t mm_s) const {
    const uint32_t v = mm_s > 0xFFFFu ? 0xFFFFu : mm_s;
    return lim_.resist_decel_mm_s2 + v * lim_.motor_slowing_per_ks / 1000u;
}

bool Envelope::bound_moved(uint16_t duty, uint32_t dt) {
    // a long pause between calls counts as 10 ms: less travel, never more
    const uint32_t step = dt > 10u ? 10u : dt;
    if (step == 0u) { return false; }
    // the motor's duty follows the output with a lag: the bound's rises with it, falls at once
    // (in 1/1000 permille)
    const uint32_t want = static_cast<uint32_t>(duty) * 1000u;
    if (want <= bound_duty_ || lim_.motor_lag_ms <= step) {
        bound_duty_ = want;
    } else {
        bound_duty_ = bound_duty_ + (want - bound_duty_) * step / lim_.motor_lag_ms;
    }
    // mm/s^2 x ms = um/s
    const uint32_t push = static_cast<uint32_t>(lim_.min_drive_accel_mm_s2) * (bound_duty_ / 1000u) / 1000u;
    const uint32_t slow = driven_slowing_mm_s2(bound_um_s_ / 1000u);
    const uint32_t v0 = bound_um_s_;
    uint32_t v1 = v0;
    if (push >= slow) {
        v1 = v0 + (push - slow) * step;
    } else {
        const uint32_t down = (slow - push) * step;
        v1 = v0 > down ? v0 - down : 0u;
    }
    bound_um_s_ = v1;
    // um/s x ms / 1000 = um (the mean of the step's ends)
    const uint32_t moved = (v0 / 2u + v1 / 2u) / 1000u * step;
    const uint32_t due = SILENT_TICKS * lim_.um_per_tick;
    bound_um_ = bound_um_ + moved > due ? due : bound_um_ + moved;
    return bound_um_ >= due;
}

bool Envelope::stalled(int16_t applied, uint32_t now_ms) {
    // the time above the level since the last edge, summed: a throttle that the speed
    // cap or the host pulses on and off is no excuse for a wheel that never turns
    const uint32_t dt = above_ ? elapsed(now_ms, above_ms_) : 0;
    above_ms_ = now_ms;
    above_ = true;
    const int8_t sign = applied > 0 ? 1 : (applied < 0 ? -1 : 0);
    if (applied == 0 || sign == -drive_sign_) {
        // coasting or braked (a wheel may lock), or reversed: no bound of its motion
        driven_since_edge_ = false;
        bound_duty_ = 0;
        bound_um_s_ = 0;
    }
    drive_sign_ = sign;
    if (sign != 0 && sign != drive_dir_) {
        bound_um_ = 0;  // a reversal: the wheel may have rocked within one slot
        drive_dir_ = sign;
    }
    if (applied != 0 && bound_moved(abs16(applied), dt)) { return true; }
    if (driven_since_edge_ && low_mm_s_ >= SILENT_CHECK_MM_S) {
        // um / (mm/s) = ms; one loop pass of slack
        const uint32_t due_ms = SILENT_TICKS * lim_.um_per_tick / low_mm_s_ + 1u;
        if (elapsed(now_ms, last_edge_ms_) > due_ms) { return true; }
    }
    if (abs16(applied) > lim_.stall_permille) {
        const uint32_t sum = stall_sum_ms_ + (dt > lim_.stall_ms ? lim_.stall_ms : dt);
        stall_sum_ms_ = sum > lim_.stall_ms ? lim_.stall_ms : sum;
        return stall_sum_ms_ >= lim_.stall_ms;
    }
    return false;
}

uint8_t Envelope::brake_rule(int16_t request, int16_t applied, uint32_t now_ms) {
    const uint32_t v = speed_mm_s(now_ms);
    const bool asked = request != 0;
    // standstill: less than one tick in a quarter second
    const bool moving = v > lim_.um_per_tick * 4u / 1000u || applied != 0;
    if ((asked || moving) &&
        (!have_answer_ || failed_ || elapsed(now_ms, answer_ms_) > lim_.front_stale_ms)) {
        return ENV_FRONT_STALE;
    }
    // the gap rules guard forward motion: a reverse request at standstill backs away
    const bool forward = request > 0 || applied > 0 || v > lim_.creep_mm_s;
    if (forward && track_ != TRACK_NONE && gap_mm(now_ms) <= stopping_distance_mm(v)) {
        return track_ == TRACK_VANISHED ? ENV_OBJECT_VANISHED : ENV_STOPPING_DISTANCE;
    }
    return ENV_NONE;
}

EnvelopeVerdict Envelope::clip(int16_t request, int16_t applied, uint32_t now_ms) {
    // the worst-case speed gain of a silent encoder under drive
    const uint32_t dt = stepped_ ? elapsed(now_ms, last_clip_ms_) : 0;
    stepped_ = true;
    last_clip_ms_ = now_ms;
    const uint16_t a = abs16(applied);
    if (a > 0 && !driven_) {
        meas_mm_s_ = measured_mm_s(now_ms);  // driving starts from the speed bound of now
        driven_ = true;
    } else if (a == 0 && driven_) {
        meas_mm_s_ = speed_mm_s(now_ms);  // what the drive may have gained, from now on falling
        growth_um_s_ = 0;
        driven_ = false;
        drive_end_ms_ = now_ms;
    }
    if (a > 0) {
        if (a > peak_applied_) { peak_applied_ = a; }
        const uint32_t step = dt > 1000u ? 1000u : dt;
        // mm/s^2 * permille * ms / 1000 = um/s
        const uint32_t g = static_cast<uint32_t>(lim_.drive_accel_mm_s2) * a / 1000u * step;
        const uint32_t cap_um = static_cast<uint32_t>(lim_.speed_cap_mm_s) * 1000u;
        growth_um_s_ = growth_um_s_ + g > cap_um ? cap_um : growth_um_s_ + g;
    }

    EnvelopeVerdict out;
    out.brake = false;
    out.limit_permille = 1000;
    out.rule = brake_rule(request, applied, now_ms);
    if (out.rule != ENV_NONE) {
        held_rule_ = out.rule;
        held_ms_ = now_ms;
    } else if (held_rule_ != ENV_NONE) {
        if (elapsed(now_ms, held_ms_) < lim_.release_ms) {
            out.rule = held_rule_;  // hold the brake a moment after the rule clears
        } else {
            held_rule_ = ENV_NONE;
        }
    }
    if (out.rule != ENV_NONE) {
        out.brake = true;
        out.limit_permille = 0;
        rule_ = out.rule;
        return out;
    }

    const uint32_t v = speed_mm_s(now_ms);
    const uint16_t want = abs16(request);
    const bool creep = deaf(now_ms) || !have_range_ || range_mm_ < stopping_distance_mm(lim_.speed_cap_mm_s) || request < 0;
    if (creep) {
        // cut at creep speed; the drive comes back only under half of it. Right after a stop the
        // worst-case speed (a tick in the time since the edge) sits just under creep speed: a
        // drive restarted there met creep speed again ~50 permille into its ramp, before the
        // wheel could turn, and the car never moved off
        if (v >= lim_.creep_mm_s) {
            creep_cut_ = true;
        } else if (v < lim_.creep_mm_s / 2u) {
            creep_cut_ = false;
        }
        out.limit_permille = creep_cut_ ? 0 : lim_.creep_permille;
        if (want > out.limit_permille) { out.rule = ENV_CREEP; }
    } else {
        creep_cut_ = false;
    }
    if (out.rule == ENV_NONE && v >= lim_.speed_cap_mm_s) {
        out.limit_permille = 0;
        if (want > 0) { out.rule = ENV_SPEED_CAP; }
    }
    if (out.rule == ENV_NONE && want > lim_.throttle_cap_permille) {
        out.limit_permille = lim_.throttle_cap_permille;
        out.rule = ENV_THROTTLE_CAP;
    }
    if (out.limit_permille > lim_.throttle_cap_permille) { out.limit_permille = lim_.throttle_cap_permille; }
    rule_ = out.rule;
    return out;
}

}  // namespace eeec
